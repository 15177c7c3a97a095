description: PD-ILOS tuned by python -m training.tune_pd (seeded random search on
  the validation paths of the config, matched rudder effort), waypoints passed at
  their wheel-over distance
pd_ilos:
  kp: 4.591106325465841
  kd: 5.383262870634033
  lookahead_L: 2.4970279239695046
  kappa: 0.07953032014623154
  switch_radius_L: 2.0
  final_radius_L: 0.5
  rudder_limit_rad: 0.6108652381980153
  control_period_nd: 0.3
  max_integral_angle_rad: 0.5235987755982988
  switching_rule: wheel_over
  wheel_over_rudder_deg: 33.23778784317472
  wheel_over_lag_L: 0.2994675200717812
search:
  trials: 400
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
  rudder_budget_deg: 12.613049719409306
  validation:
    interval_steps: 40000
    seed: 20240
    n_paths: 8
    n_waypoints: 6
    segment_min_L: 5.0
    segment_max_L: 12.0
    max_turn_deg: 150.0
    n_episodes: 64
    min_success: 0.8
    start_after_steps: 80000
    keep_snapshots: true
    selection_rule: error_and_effort
    selection_rudder_weight_L_per_deg: 0.02
  validation_config: sac_preview.yaml
  completion: v2
  budget_from_pd_tuned: true
  best_trial: 118
  best_rms_cte_L: 0.5625356254922911
  best_mean_abs_rudder_deg: 12.582172338081829
  paper_rms_cte_L: 0.7003146347222783
  paper_mean_abs_rudder_deg: 11.776976084497402
  ddpg_rms_cte_L: null
  wall_s: 16.9
