"""Short training runs for tests: one place that shrinks a shipped training config.

`tiny_config(name)` loads `training/configs/<name>.yaml` and shrinks it to a run of `total`
transitions on 8 ships, learning from 64 stored transitions on, a log row every 160, no
checkpoints and no validation. Used by the trainer, learner and benchmark tests alike.
"""
from __future__ import annotations

from training.config import TrainConfig, load_config
from training.train import REPO_ROOT


def tiny_config(name: str = "ddpg_paper", total: int = 480, seed: int = 0) -> TrainConfig:
    """`training/configs/<name>.yaml`, shrunk to a test's budget (module docstring)."""
    cfg = load_config(REPO_ROOT / f"training/configs/{name}.yaml")
    cfg.seed, cfg.total_steps, cfg.num_envs = seed, total, 8
    cfg.log_interval_steps, cfg.checkpoint_interval_steps = 160, 0
    cfg.validation.start_after_steps = 10 ** 9
    cfg.ddpg.learning_starts = 64
    return cfg
