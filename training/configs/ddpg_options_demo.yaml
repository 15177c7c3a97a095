# Short demonstration run of the learned-control options (not a result): rich observation
# (anticipation, rudder, onboard wind/current), multi-waypoint episodes with corners of varied
# sharpness, a reward pricing rudder angle and rate, selection on error and effort.
#   python -m training.train --config training/configs/ddpg_options_demo.yaml --total-steps 40000
name: ddpg_options_demo
seed: 0
total_steps: 40000
env:
  observation_names: [cross_track_error_L, course_error_rad, distance_to_waypoint_L, yaw_rate_nd,
                      next_turn_rad, next_segment_length_L, rudder_angle_rad,
                      relative_wind_u_nd, relative_wind_v_nd, current_u_nd, current_v_nd]
  observation_scale: [4.0, 3.14159, 20.0, 0.25, 3.14159, 10.0, 0.61, 2.0, 2.0, 1.0, 1.0]
  episode_waypoints: 4
  segment_min_L: 5.0
  segment_max_L: 12.0
  min_turn_deg: 20.0
  max_turn_deg: 130.0
  max_steps: 320
  distance_reward_to: goal_along_path
  rudder_angle_penalty: 0.1
  rudder_change_penalty: 0.5
validation:
  interval_steps: 20000
  start_after_steps: 20000
  n_paths: 4
  n_episodes: 20
  min_success: 0.0
  selection_rule: error_and_effort
  selection_rudder_weight_L_per_deg: 0.02
  keep_snapshots: false
controller:
  switch_radius_L: 2.0
