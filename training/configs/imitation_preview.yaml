# Imitation of the NMPC by the preview policy (training/imitation.py): behaviour cloning on
# noise-perturbed NMPC rollouts, then DAgger rounds (Ross, Gordon, Bagnell 2011). The
# training distribution, observation, network shape, validation paths and selection rule
# are those of base_config (the preview configs' mixed paths and randomised sea); the result
# is the actor that sac_preview_from_bc.yaml fine-tunes. Sizes here are a first full run's,
# not tuned; a smoke run passes --expert-states / --dagger-states / --rounds.
name: imitation_preview
seed: 0                       # network init, validation split, noise and expert/learner mixing
base_config: training/configs/sac_preview.yaml
expert: {}                    # kcs_nmpc.nmpc.NMPCConfig fields over its defaults (the
                              # circles of acceptance follow the env's: 1 L, 0.5 L)
data:
  num_envs: 16                # ships sailed side by side, one NMPC each
  states: 60000               # labelled states of the expert rollouts (round 0)
  noise_sigma_deg: 4.0        # Gaussian noise on the applied command (the DDPG recipe's 0.0698 rad)
  seed: 31000                 # path seed of round i: 31000 + i; sea seed: that + 1000000
dagger:
  rounds: 3
  states_per_round: 30000
  beta: 0.5                   # round i drives with the expert at each decision w.p. 0.5 ** i
  noise_sigma_deg: 2.0
fit:
  epochs: 40
  batch_size: 256
  learning_rate: 0.001
  validation_fraction: 0.1    # share of the episodes held back (whole episodes)
