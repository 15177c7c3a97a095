# Ocean current at the ship, published by kcs_sim/disturbance (a sample, for the record and
# for tools; the simulator applies the SeaState description, see SeaState.msg).

std_msgs/Header header        # stamp: simulation time; frame_id: "ned"
float64 speed_mps             # current speed over ground, >= 0 [m/s]
float64 to_direction_rad      # direction the water flows TO (oceanographic convention),
                              # NED, clockwise from north [rad]; 0 = a current setting north
