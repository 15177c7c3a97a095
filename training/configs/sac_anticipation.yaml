# SAC variant (not the paper's agent): the anticipation
# observation (heading change at the active waypoint and length of the next segment) and the
# rudder angle, multi-waypoint episodes with corners of varied sharpness (20-130 deg), a reward
# that prices the rudder rate, selection on error and effort. Same learner core and SAC
# pieces as sac_paper.yaml.
name: sac_anticipation
algorithm: sac
seed: 0
total_steps: 1280000
num_envs: 16
env:
  dt_nd: 0.3
  goal_radius_L: 0.5
  goal_reward: 100.0
  goal_distance_min_L: 8.0
  goal_distance_max_L: 28.0
  observation_names: [cross_track_error_L, course_error_rad, distance_to_waypoint_L, yaw_rate_nd,
                      next_turn_rad, next_segment_length_L, rudder_angle_rad]
  observation_scale: [4.0, 3.14159, 20.0, 0.25, 3.14159, 10.0, 0.61]
  cross_track_penalty: 1.0
  episode_waypoints: 4
  segment_min_L: 5.0
  segment_max_L: 12.0
  min_turn_deg: 20.0
  max_turn_deg: 130.0
  max_steps: 320
  switch_radius_L: 2.0
  distance_reward_to: goal_along_path
  rudder_angle_penalty: 0.0
  rudder_change_penalty: 0.5
ddpg:
  learning_rate: 0.0008
  actor_hidden: [64, 64]
  critic_hidden: [64, 64]
  activation: tanh
  gamma: 0.97
  batch_size: 32
  noise_sigma_rad: 0.0698
  train_every_transitions: 10   # "update frequency 10" = 1 gradient step per 10 transitions
  gradient_steps: 1
  tau: 0.02
  buffer_size: 100000
  actor_preact_penalty: 0.0
validation:
  selection_rule: error_and_effort
  selection_rudder_weight_L_per_deg: 0.02
controller:
  switch_radius_L: 2.0
  final_radius_L: 0.5
sac:
  init_alpha: 1.0
  target_entropy: -1.0
  log_std_min: -20.0
  log_std_max: 2.0
