# TD3 (Fujimoto, van Hoof, Meger 2018) on the shipped recipe's MDP: the same env, learner core
# (ddpg: section: lr, 64x64 tanh, gamma, batch, tau, "update frequency 10", replay) and
# controller as ddpg_paper.yaml, so that only the algorithm differs. TD3's own pieces are the
# paper's: twin critics, target policy smoothing (sigma 0.2, clip 0.5 in normalised action
# units), actor and target updated every 2 critic updates; exploration N(0, 0.1) of the largest
# action = 0.1 x 35 deg = 0.0611 rad (the DDPG recipe uses 0.0698 rad).
name: td3_paper
algorithm: td3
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
  noise_sigma_rad: 0.0611   # TD3 paper: 0.1 of the largest action
  train_every_transitions: 10   # "update frequency 10" = 1 gradient step per 10 transitions
  gradient_steps: 1
  tau: 0.02
  buffer_size: 100000
  actor_preact_penalty: 0.01
controller:
  switch_radius_L: 2.0          # intermediate waypoints (ours; 1 L and 1.5 L were worse)
  final_radius_L: 0.5
td3:
  policy_delay: 2
  target_noise: 0.2
  target_noise_clip: 0.5
