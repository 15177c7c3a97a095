# Issue 10: the ellipse of ellipse_calm at 10 kn (0.8 rev/s) in the named sea state
# bft8_c05_slow of kcs_sim/sea_states.yaml: Beaufort 8 (19 m/s from 090 deg, Blendermann loads
# of the loaded container ship, Gauss-Markov gusts) and a 0.5 m/s current flowing to 270 deg.
# The ship starts at the steady speed of the revolutions (kcs_sim.model.steady_surge_nd).
name: ellipse_storm_slow
description: "Ellipse 14 L x 10 L at 10 kn in Beaufort 8 with a 0.5 m/s current (sea state bft8_c05_slow)."
path:
  generator: ellipse
start:
  x_L: 14.0
  y_L: 0.0
  psi_deg: 90.0
  u_nd: 1.0
sea_state: bft8_c05_slow
