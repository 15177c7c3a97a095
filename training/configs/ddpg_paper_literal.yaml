# The paper's settings read literally (section 4 and Table I), raw observation, no extras.
# Kept for comparison: with these, most seeds lock (rudder pinned at +-35 deg, ship circling,
# success 0 %); see docs/training.md.
name: ddpg_paper_literal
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
  observation_scale: [1.0, 1.0, 1.0, 1.0]   # raw [d_c (L), chi_e (rad), d_wp (L), r']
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
controller:
  switch_radius_L: 1.0
