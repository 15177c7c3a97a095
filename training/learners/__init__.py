"""Learners: the stacked-network core (``stacked``: K seeds of one MLP as batched matmuls),
DDPG (``ddpg``: the replay buffer and the learner), TD3 and SAC (``twin_critic``)."""
