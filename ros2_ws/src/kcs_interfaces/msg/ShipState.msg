# State of the simulated ship, published by kcs_sim/simulator once per publish period.
# Full-scale SI units. Earth frame NED: x north, y east, z down; heading clockwise from north.
# Body frame: x forward, y starboard, z down.

std_msgs/Header header        # stamp: simulation time (/clock); frame_id: "ned"
uint64 step                   # index k of this state; a RudderCommand answering it carries step = k

float64 x_north_m             # position of midship, north of the origin [m]
float64 y_east_m              # position of midship, east of the origin [m]
float64 heading_rad           # psi, from north, clockwise positive, wrapped to [-pi, pi) [rad]

float64 surge_mps             # u, body x (forward) velocity through the water [m/s]
float64 sway_mps              # v, body y (starboard) velocity through the water [m/s]
                              # (over ground = through the water + the current, below)
float64 yaw_rate_radps        # r, about body z (down), positive turning to starboard [rad/s]
float64 speed_mps             # U = sqrt(u^2 + v^2) [m/s]
float64 drift_angle_rad       # beta = atan2(-v, u) [rad]

float64 rudder_angle_rad      # delta, actual rudder angle, positive turns the ship to starboard [rad]
float64 rudder_command_rad    # delta_c held during the step that led to this state (saturated) [rad]
string controller             # source whose command was applied in that step ("pd", "ddpg", ...),
                              # or "hold" / "amidships" when the command timed out
uint32 rejected_commands      # non-finite commands rejected since start or reset
uint32 command_timeouts       # steps taken without an answer from the active controller

float64 wind_speed_mps        # wind applied in that step [m/s]
float64 wind_from_rad         # direction the wind comes FROM, NED, clockwise from north [rad]
float64 current_speed_mps     # current applied in that step (signed: < 0 flows the other way) [m/s]
float64 current_to_rad        # direction the current flows TO, NED, clockwise from north [rad]
