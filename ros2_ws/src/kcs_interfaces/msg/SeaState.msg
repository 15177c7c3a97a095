# The sea the simulator applies (issue 10), published latched by kcs_sim/disturbance on
# /kcs/sea_state. A description, not a sample: the simulator evaluates the gusts and the tide
# at its own step times (kcs_sim.sea.SeaSampler), so that a lockstep run equals the in-process
# run. Validated on receipt with kcs_sim.sea (a bad message is refused with the field named).

std_msgs/Header header          # stamp: simulation time of the change; frame_id: "ned"
string name                     # sea-state name (sea_states.yaml) or "" for a custom sea
string wind_model               # wind load model: "paper" | "blendermann"
float64 wind_speed_mps          # mean true wind speed at 10 m, >= 0 [m/s]
float64 wind_from_direction_rad # direction the wind comes FROM (meteorological), NED,
                                # clockwise from north [rad]
string gust_model               # "none" | "gauss_markov" | "spectrum" (NORSOK)
float64 gust_std_mps            # gust standard deviation [m/s]; < 0 = not given (spectrum:
                                # the NORSOK level)
float64 gust_time_constant_s    # Gauss-Markov correlation time [s]
float64 gust_direction_std_rad  # standard deviation of the direction gust [rad]
uint32 gust_seed                # seed of the gust process (same seed, same wind)
float64 current_speed_mps       # mean current speed, >= 0 [m/s]
float64 current_to_direction_rad  # direction the current flows TO, NED, clockwise from north [rad]
float64 tidal_amplitude_mps     # tidal sinusoid amplitude [m/s]: speed(t) = current_speed_mps
                                # + tidal_amplitude_mps sin(2 pi t / tidal_period_s + phase)
float64 tidal_period_s          # tidal period [s] (0 = no tide; M2 is 44714 s)
float64 tidal_phase_rad         # tidal phase at t = 0 [rad]
float64 propeller_rps           # propeller revolutions [rev/s] (design 1.925, 24 kn)
