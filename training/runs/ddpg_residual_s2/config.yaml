name: ddpg_residual
seed: 2
total_steps: 1280000
num_envs: 16
log_interval_steps: 10000
checkpoint_interval_steps: 160000
lock_check_after_steps: 100000
lock_saturation_frac: 0.9
stop_on_lock: false
algorithm: ddpg
env:
  dt_nd: 0.3
  substeps: 3
  max_steps: 320
  goal_radius_L: 0.5
  goal_reward: 100.0
  goal_distance_min_L: 8.0
  goal_distance_max_L: 28.0
  start_u_nd: 1.0
  start_psi_rad: 0.0
  missed_waypoint: true
  observation_scale:
  - 4.0
  - 3.14159
  - 20.0
  - 0.25
  - 3.14159
  - 10.0
  - 0.61
  rudder_angle_penalty: 0.5
  rudder_change_penalty: 0.5
  cross_track_penalty: 1.0
  wind_speed_nd: 0.0
  wind_to_rad: 0.0
  observation_names:
  - cross_track_error_L
  - course_error_rad
  - distance_to_waypoint_L
  - yaw_rate_nd
  - next_turn_rad
  - next_segment_length_L
  - rudder_angle_rad
  episode_waypoints: 4
  segment_min_L: 5.0
  segment_max_L: 12.0
  max_turn_deg: 130.0
  switch_radius_L: 2.1131803986430975
  distance_reward_to: goal_along_path
  min_turn_deg: 0.0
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
    wind_speed_mps:
    - 0.0
    - 20.0
    current_speed_mps:
    - 0.0
    - 1.0
    propeller_rps:
    - 0.8
    - 1.925
    seed: 0
ddpg:
  learning_rate: 0.0008
  actor_hidden:
  - 64
  - 64
  critic_hidden:
  - 64
  - 64
  activation: tanh
  gamma: 0.97
  batch_size: 32
  noise_sigma_rad: 0.0349
  noise_mu_rad: 0.0
  train_every_transitions: 10
  gradient_steps: 1
  tau: 0.02
  buffer_size: 100000
  learning_starts: 1000
  actor_preact_penalty: 0.0
  grad_clip_norm: 0.0
  action_scale_rad: 0.6108652381980153
td3:
  policy_delay: 2
  target_noise: 0.2
  target_noise_clip: 0.5
sac:
  init_alpha: 1.0
  target_entropy: null
  alpha_learning_rate: null
  log_std_min: -20.0
  log_std_max: 2.0
validation:
  interval_steps: 40000
  seed: 20240
  n_paths: 8
  n_waypoints: 6
  segment_min_L: 5.0
  segment_max_L: 10.0
  max_turn_deg: 60.0
  n_episodes: 100
  min_success: 0.0
  start_after_steps: 40000
  keep_snapshots: false
  selection_rule: error_and_effort
  selection_rudder_weight_L_per_deg: 0.02
controller:
  switch_radius_L: 2.1131803986430975
  final_radius_L: 0.5
