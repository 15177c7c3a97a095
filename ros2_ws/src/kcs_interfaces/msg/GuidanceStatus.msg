# Output of the ILOS guidance node for one ship state. Full-scale SI, NED.

std_msgs/Header header        # stamp: simulation time of the state answered
uint64 step                   # ShipState.step this answers
float64 desired_heading_rad   # psi_d from ILOS, NED, clockwise from north [rad]
float64 cross_track_error_m   # y_e to the active segment; positive = ship to starboard (right)
                              # of the segment direction [m]
float64 along_track_m         # distance travelled along the active segment from its start [m]
float64 course_error_rad      # chi_e = ssa(ship course over ground - segment course) [rad]; > 0: heading to starboard of the path
float64 distance_to_waypoint_m  # distance to the active waypoint [m]
uint32 active_waypoint_index  # index into the path's waypoints (0-based)
float64 ilos_integral_m       # ILOS integral state y_int [m]
bool finished                 # true once the last waypoint is reached
