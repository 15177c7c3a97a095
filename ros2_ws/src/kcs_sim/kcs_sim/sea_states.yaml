# Named sea states: calm and Beaufort 4 / 6 / 8, each alone and with a 0.5 and a
# 1.0 m/s current, at the design speed (24 kn, 1.925 rev/s) and at a slow speed (0.8 rev/s,
# about 10 kn through the water: kcs_sim.model.steady_surge_nd(0.8) = 0.416 U_des = 10.0 kn).
# Loaded by kcs_sim.sea.load_sea_states (strict: unknown keys, strings for numbers, NaN and
# out-of-range values are refused with the field named). Scenarios, the evaluation and the
# training env refer to them by name.
#
# Choices (ours, stated): wind FROM 090 deg (an easterly: a beam wind on the north-south legs
# of the ellipse and the eight), the mean speed the middle of the Beaufort band at 10 m
# (Bft 4: 5.5-7.9 -> 6.7, Bft 6: 10.8-13.8 -> 12.3, Bft 8: 17.2-20.7 -> 19.0 m/s), the
# Blendermann container-ship-loaded loads, Gauss-Markov gusts with a standard deviation of
# 15 % of the mean (a turbulence intensity typical at sea) and a 60 s correlation time, seed 1.
# The current flows TO 270 deg (west), with the wind's push on those legs: the hard case.
# calm uses the paper model at 0 m/s: no wind force at all, today's calm water.
sea_states:
  calm: {}
  calm_c05: {current: {speed_mps: 0.5, to_deg: 270.0}}
  calm_c10: {current: {speed_mps: 1.0, to_deg: 270.0}}
  bft4: {wind: {model: blendermann, speed_mps: 6.7, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.005, time_constant_s: 60.0, seed: 1}}}
  bft4_c05: {wind: {model: blendermann, speed_mps: 6.7, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.005, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 0.5, to_deg: 270.0}}
  bft4_c10: {wind: {model: blendermann, speed_mps: 6.7, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.005, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 1.0, to_deg: 270.0}}
  bft6: {wind: {model: blendermann, speed_mps: 12.3, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.845, time_constant_s: 60.0, seed: 1}}}
  bft6_c05: {wind: {model: blendermann, speed_mps: 12.3, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.845, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 0.5, to_deg: 270.0}}
  bft6_c10: {wind: {model: blendermann, speed_mps: 12.3, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.845, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 1.0, to_deg: 270.0}}
  bft8: {wind: {model: blendermann, speed_mps: 19.0, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 2.85, time_constant_s: 60.0, seed: 1}}}
  bft8_c05: {wind: {model: blendermann, speed_mps: 19.0, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 2.85, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 0.5, to_deg: 270.0}}
  bft8_c10: {wind: {model: blendermann, speed_mps: 19.0, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 2.85, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 1.0, to_deg: 270.0}}
  calm_slow: {propeller_rps: 0.8}
  calm_c05_slow: {current: {speed_mps: 0.5, to_deg: 270.0}, propeller_rps: 0.8}
  calm_c10_slow: {current: {speed_mps: 1.0, to_deg: 270.0}, propeller_rps: 0.8}
  bft4_slow: {wind: {model: blendermann, speed_mps: 6.7, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.005, time_constant_s: 60.0, seed: 1}}, propeller_rps: 0.8}
  bft4_c05_slow: {wind: {model: blendermann, speed_mps: 6.7, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.005, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 0.5, to_deg: 270.0}, propeller_rps: 0.8}
  bft4_c10_slow: {wind: {model: blendermann, speed_mps: 6.7, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.005, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 1.0, to_deg: 270.0}, propeller_rps: 0.8}
  bft6_slow: {wind: {model: blendermann, speed_mps: 12.3, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.845, time_constant_s: 60.0, seed: 1}}, propeller_rps: 0.8}
  bft6_c05_slow: {wind: {model: blendermann, speed_mps: 12.3, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.845, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 0.5, to_deg: 270.0}, propeller_rps: 0.8}
  bft6_c10_slow: {wind: {model: blendermann, speed_mps: 12.3, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 1.845, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 1.0, to_deg: 270.0}, propeller_rps: 0.8}
  bft8_slow: {wind: {model: blendermann, speed_mps: 19.0, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 2.85, time_constant_s: 60.0, seed: 1}}, propeller_rps: 0.8}
  bft8_c05_slow: {wind: {model: blendermann, speed_mps: 19.0, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 2.85, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 0.5, to_deg: 270.0}, propeller_rps: 0.8}
  bft8_c10_slow: {wind: {model: blendermann, speed_mps: 19.0, from_deg: 90.0, gust: {model: gauss_markov, std_mps: 2.85, time_constant_s: 60.0, seed: 1}}, current: {speed_mps: 1.0, to_deg: 270.0}, propeller_rps: 0.8}
