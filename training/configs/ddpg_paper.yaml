# Shipped recipe: the paper's MDP (section 4) and Table I hyper-parameters, plus (see
# docs/training.md, "What the shipped recipe adds"):
#   env.observation_scale       each observation component divided to order 1 (learns at all)
#   ddpg.actor_preact_penalty   small penalty on the actor's pre-tanh output (no tanh lock)
#   env.cross_track_penalty     reward option -w |d_c| per step (tighter tracking)
#   controller.switch_radius_L  2 L circle of acceptance for the intermediate waypoints
# and the shipped snapshot chosen on seeded random multi-waypoint validation paths.
name: ddpg_paper
seed: 0
total_steps: 1280000          # Table I "Trained Duration"
num_envs: 16
env:
  dt_nd: 0.3
  max_steps: 160
  goal_radius_L: 0.5
  goal_reward: 100.0
  goal_distance_min_L: 8.0
  goal_distance_max_L: 28.0
  observation_scale: [4.0, 3.14159, 20.0, 0.25]   # each component to order 1
  rudder_angle_penalty: 0.0
  rudder_change_penalty: 0.0
  cross_track_penalty: 1.0      # reward option: -1.0 |d_c| per step (d_c in L)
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
  actor_preact_penalty: 0.01
controller:
  switch_radius_L: 2.0          # intermediate waypoints (ours; 1 L and 1.5 L were worse)
  final_radius_L: 0.5
