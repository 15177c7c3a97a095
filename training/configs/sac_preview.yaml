# SAC with the preview observation (not the paper's agent): the path ahead (8 points
# along the arclength out to 10 L, in the body frame), the signed error to the polyline, u, v,
# r', the rudder angle and the last command (kcs_drl_agent.observation, kind preview); the
# path reward (progress along the polyline, distance to it, rudder angle and rate, no waypoint
# bonus; training/envs/paper_mdp.py); mixed training paths (corners of 0-160 deg, legs
# 2.5-22 L, arcs of 11-60 L radius; training/envs/training_paths.py) in a randomised sea
# (wind, current, propeller revolutions). The training distribution of the preview policies:
# fixed here before any of them runs on the held-out suite. total_steps is the full run's;
# a smoke run passes --total-steps.
name: sac_preview
algorithm: sac
seed: 0
total_steps: 2560000
num_envs: 16
env:
  dt_nd: 0.3
  max_steps: 400                # 8 waypoints: up to about 110 L of path at 0.3 L a step
  observation_kind: preview
  # the path ahead at 0.5..10 L of arclength (the wheel-over distance of a 160 deg corner on a
  # 1.5 L radius is 8.5 L), body frame; then e, u, v, r', rudder angle, last command
  observation_names: [preview_0.5L_x_L, preview_0.5L_y_L, preview_1L_x_L, preview_1L_y_L,
                      preview_2L_x_L, preview_2L_y_L, preview_3L_x_L, preview_3L_y_L,
                      preview_4.5L_x_L, preview_4.5L_y_L, preview_6L_x_L, preview_6L_y_L,
                      preview_8L_x_L, preview_8L_y_L, preview_10L_x_L, preview_10L_y_L,
                      path_cross_track_error_L, u_nd, v_nd, yaw_rate_nd, rudder_angle_rad, last_command_rad]
  observation_scale: [0.5, 0.5, 1, 1, 2, 2, 3, 3, 4.5, 4.5, 6, 6, 8, 8, 10, 10, 2, 1, 0.3, 0.5, 0.61, 0.61]
  progress_window_L: [1.0, 3.0]
  reward_kind: path
  progress_reward: 1.0
  path_distance_penalty: 1.0
  off_path_limit_L: 8.0
  end_tolerance_L: 1.0          # a "success" ends within 1 L of the path
  rudder_angle_penalty: 0.1
  rudder_change_penalty: 0.5
  cross_track_penalty: 0.0
  path_kind: mixed
  episode_waypoints: 8
  first_leg_max_bearing_deg: 45.0
  segment_min_L: 2.5            # held-out legs are 4-18 L
  segment_max_L: 22.0
  min_turn_deg: 0.0             # held-out corners are 90-150 deg
  max_turn_deg: 160.0
  arc_probability: 0.3
  arc_radius_L: [11.0, 60.0]    # held-out arcs: 20-40 L
  arc_turn_deg: [45.0, 270.0]
  arc_chord_L: [1.5, 4.0]
  switch_radius_L: 1.0
  goal_radius_L: 0.5
  sea:                          # domain randomisation per episode and ship (training.envs.sea)
    mode: random
    wind_speed_mps: [0.0, 22.0]         # Beaufort 8 is 17.2-20.7 m/s
    wind_from_deg: [-180.0, 180.0]
    current_speed_mps: [0.0, 1.2]
    current_to_deg: [-180.0, 180.0]
    propeller_rps: [0.7, 2.0]           # design 1.925, the slow case 0.8
    seed: 7
ddpg:
  learning_rate: 0.0008
  actor_hidden: [128, 128]
  critic_hidden: [128, 128]
  activation: tanh
  gamma: 0.98
  batch_size: 64
  train_every_transitions: 10
  gradient_steps: 1
  tau: 0.02
  buffer_size: 200000
  noise_sigma_rad: 0.0698
  actor_preact_penalty: 0.0
validation:                     # selection on seeded random paths, never the held-out suite
  interval_steps: 40000
  start_after_steps: 80000
  seed: 20240
  n_paths: 8
  n_waypoints: 6
  segment_min_L: 5.0
  segment_max_L: 12.0
  max_turn_deg: 150.0
  n_episodes: 64
  min_success: 0.5              # share of training-distribution episodes that reach the end:
                                # the NMPC expert reaches 0.61 on 64 of them (its model is calm
                                # water; these seas hold currents to 1.2 m/s at 0.7 rev/s)
  selection_rule: priced_error   # RMS + 0.02 L/deg x |rudder|, no 0.5 L completion count: no
                                # feasible turn passes a 150 deg corner within 0.5 L, so that
                                # count (0 or 1 of 8) was noise that outranked the error
  selection_rudder_weight_L_per_deg: 0.02
controller:
  switch_radius_L: 1.0          # the manager only says when the path is finished
  final_radius_L: 0.5
sac:
  init_alpha: 1.0
  target_entropy: -1.0
  log_std_min: -20.0
  log_std_max: 2.0
