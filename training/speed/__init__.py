"""Speed benchmarks (figures printed, never asserted): the trainer against Stable-Baselines3
(``trainer``) and the learning curves of our TD3 / SAC against theirs (``learning_curves``)."""
