# Residual DDPG: the tuned PD-ILOS (training/configs/pd_tuned.yaml) plus a learned
# correction bounded by 5 deg (kcs_drl_agent.action, residual mode): with a zero correction it
# is pd_tuned exactly. The correction sees the paper's observation plus the next corner
# (anticipation) and the rudder angle; episodes of 4 waypoints with corners of 0-130 deg;
# Beaufort 0-8 wind, currents to 1 m/s, propeller 0.8-1.925 rev/s drawn per episode; the reward
# prices the cross-track error, the rudder angle and its rate. Selection on error and effort
# on the validation paths (never the held-out suite, which the benchmark asserts).
#   python -m training.train --config training/configs/ddpg_residual.yaml --seeds 0 1 2
name: ddpg_residual
seed: 0
total_steps: 1280000          # Table I "Trained Duration"
num_envs: 16
env:
  dt_nd: 0.3
  max_steps: 320
  goal_radius_L: 0.5
  goal_reward: 100.0
  observation_names: [cross_track_error_L, course_error_rad, distance_to_waypoint_L, yaw_rate_nd,
                      next_turn_rad, next_segment_length_L, rudder_angle_rad]
  observation_scale: [4.0, 3.14159, 20.0, 0.25, 3.14159, 10.0, 0.61]
  episode_waypoints: 4
  segment_min_L: 5.0
  segment_max_L: 12.0
  min_turn_deg: 0.0
  max_turn_deg: 130.0
  switch_radius_L: 2.1131803986430975
  distance_reward_to: goal_along_path
  cross_track_penalty: 1.0
  rudder_angle_penalty: 0.5
  rudder_change_penalty: 0.5
  action_mode: residual
  residual_limit_deg: 5.0
  residual_pd_ilos:
    kp: 2.9200089320384377
    kd: 2.173185194666129
    lookahead_L: 2.640504391338222
    kappa: 0.14798509604469998
    switch_radius_L: 2.1131803986430975
    final_radius_L: 0.5
  sea:
    mode: random
    wind_speed_mps: [0.0, 20.0]
    current_speed_mps: [0.0, 1.0]
    propeller_rps: [0.8, 1.925]
    seed: 0
ddpg:
  learning_rate: 0.0008
  actor_hidden: [64, 64]
  critic_hidden: [64, 64]
  activation: tanh
  gamma: 0.97
  batch_size: 32
  noise_sigma_rad: 0.0349
  train_every_transitions: 10
  gradient_steps: 1
  tau: 0.02
  buffer_size: 100000
  actor_preact_penalty: 0.0
validation:
  interval_steps: 40000
  start_after_steps: 40000
  n_paths: 8
  n_episodes: 100
  min_success: 0.0
  selection_rule: error_and_effort
  selection_rudder_weight_L_per_deg: 0.02
  keep_snapshots: false
controller:
  switch_radius_L: 2.1131803986430975
  final_radius_L: 0.5
