description: PD-ILOS tuned by python -m training.tune_pd (seeded random search on
  the validation paths of the config, matched rudder effort), waypoints passed at
  their wheel-over distance
pd_ilos:
  kp: 3.227362853335771
  kd: 2.674704078492075
  lookahead_L: 3.977651617220215
  kappa: 0.15604336987315529
  switch_radius_L: 2.0
  final_radius_L: 0.5
  rudder_limit_rad: 0.6108652381980153
  control_period_nd: 0.3
  max_integral_angle_rad: 0.5235987755982988
  switching_rule: wheel_over
  wheel_over_rudder_deg: 22.49536434606938
  wheel_over_lag_L: 1.3102899376750927
search:
  trials: 600
  seed: 0
  switching_rule: wheel_over
  ranges:
    kp:
    - 1.0
    - 6.0
    kd:
    - 1.0
    - 12.0
    lookahead_L:
    - 1.0
    - 4.0
    kappa:
    - 0.0
    - 0.4
    wheel_over_rudder_deg:
    - 10.0
    - 35.0
    wheel_over_lag_L:
    - 0.0
    - 1.5
  rudder_budget_deg: 5.796440112090659
  validation:
    interval_steps: 40000
    seed: 20240
    n_paths: 8
    n_waypoints: 6
    segment_min_L: 5.0
    segment_max_L: 10.0
    max_turn_deg: 60.0
    n_episodes: 100
    min_success: 0.98
    start_after_steps: 200000
    keep_snapshots: true
    selection_rule: paths_then_rms
    selection_rudder_weight_L_per_deg: 0.0
  best_trial: 481
  best_rms_cte_L: 0.12006845879782599
  best_mean_abs_rudder_deg: 5.770610275260388
  paper_rms_cte_L: 0.4521933909307103
  paper_mean_abs_rudder_deg: 6.8538380535179195
  ddpg_rms_cte_L: null
  wall_s: 102.6
