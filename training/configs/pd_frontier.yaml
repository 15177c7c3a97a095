description: PD-ILOS tuned at several mean |rudder| budgets by python -m training.tune_pd
  --frontier-budgets-deg (one seeded random search on the validation paths of the
  config; never the held-out benchmark)
search:
  trials: 300
  seed: 0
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
    switch_radius_L:
    - 0.75
    - 3.0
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
  wall_s: 6.5
frontier:
- budget_deg: 4.5
  trial: 195
  val_rms_cte_L: 0.15583407882376685
  val_mean_abs_rudder_deg: 4.528688448279132
  pd_ilos:
    kp: 4.145403947707552
    kd: 3.4767940720024813
    lookahead_L: 2.671412637475849
    kappa: 0.30870891078395885
    switch_radius_L: 2.351748669431422
    final_radius_L: 0.5
    rudder_limit_rad: 0.6108652381980153
    control_period_nd: 0.3
    max_integral_angle_rad: 0.5235987755982988
- budget_deg: 4.75
  trial: 109
  val_rms_cte_L: 0.14776551023803908
  val_mean_abs_rudder_deg: 4.680349100098014
  pd_ilos:
    kp: 5.342155772086148
    kd: 4.476054843362649
    lookahead_L: 2.52419259026887
    kappa: 0.23774984100510355
    switch_radius_L: 2.375350891345028
    final_radius_L: 0.5
    rudder_limit_rad: 0.6108652381980153
    control_period_nd: 0.3
    max_integral_angle_rad: 0.5235987755982988
- budget_deg: 5.5
  trial: 85
  val_rms_cte_L: 0.1400162682978884
  val_mean_abs_rudder_deg: 5.323952414165462
  pd_ilos:
    kp: 3.641412200284965
    kd: 3.4915043525059994
    lookahead_L: 3.332632371645116
    kappa: 0.0680314006459466
    switch_radius_L: 2.048695385219829
    final_radius_L: 0.5
    rudder_limit_rad: 0.6108652381980153
    control_period_nd: 0.3
    max_integral_angle_rad: 0.5235987755982988
- budget_deg: 6.0
  trial: 231
  val_rms_cte_L: 0.11602363977349327
  val_mean_abs_rudder_deg: 5.646794932880089
  pd_ilos:
    kp: 2.9200089320384377
    kd: 2.173185194666129
    lookahead_L: 2.640504391338222
    kappa: 0.14798509604469998
    switch_radius_L: 2.1131803986430975
    final_radius_L: 0.5
    rudder_limit_rad: 0.6108652381980153
    control_period_nd: 0.3
    max_integral_angle_rad: 0.5235987755982988
- budget_deg: 8.0
  trial: 179
  val_rms_cte_L: 0.09549972264190808
  val_mean_abs_rudder_deg: 7.041911951801866
  pd_ilos:
    kp: 3.5244478187908963
    kd: 1.9387284584625941
    lookahead_L: 2.346945961937789
    kappa: 0.11647855905834921
    switch_radius_L: 1.9377413504936405
    final_radius_L: 0.5
    rudder_limit_rad: 0.6108652381980153
    control_period_nd: 0.3
    max_integral_angle_rad: 0.5235987755982988
