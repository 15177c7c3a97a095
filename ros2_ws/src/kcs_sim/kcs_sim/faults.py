"""Faults between a controller and the ship, as a pure stage (no rclpy).

The simulator (node and core) and the in-process fault evaluation pass every command through
the same :class:`FaultStage`, step by step:

- latency ``latency_steps`` = d: the command answering state k reaches the ship at step k + d
  (steps 0 .. d-1 get none);
- drops: each command is lost with probability ``drop_probability``, drawn from a generator
  seeded with ``seed`` (one draw per step, so the pattern does not depend on the commands);
- a frozen controller: from step ``freeze_at_step`` on, nothing arrives (-1: never).

A step for which nothing arrives is a miss: the simulator core then holds the last applied
command for at most ``hold_limit_steps`` consecutive misses and puts the rudder amidships (0)
after that; the published state says which (ShipState.controller 'hold' / 'amidships', and
command_timeouts counts the misses). See docs/faults.md.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Deque, Optional

import numpy as np

MAX_LATENCY_STEPS = 1000


@dataclass(frozen=True)
class FaultConfig:
    """latency_steps [steps], drop_probability [-] in [0, 1], seed, freeze_at_step (-1 never)."""

    latency_steps: int = 0
    drop_probability: float = 0.0
    seed: int = 0
    freeze_at_step: int = -1

    def __post_init__(self) -> None:
        if not (isinstance(self.latency_steps, int) and 0 <= self.latency_steps
                <= MAX_LATENCY_STEPS):
            raise ValueError(f'latency_steps must be an integer in [0, {MAX_LATENCY_STEPS}], '
                             f'got {self.latency_steps!r}')
        if not (math.isfinite(self.drop_probability) and 0.0 <= self.drop_probability <= 1.0):
            raise ValueError(f'drop_probability must be in [0, 1], got '
                             f'{self.drop_probability!r}')
        if not (isinstance(self.freeze_at_step, int) and self.freeze_at_step >= -1):
            raise ValueError(f'freeze_at_step must be an integer >= -1, got '
                             f'{self.freeze_at_step!r}')

    @property
    def active(self) -> bool:
        """True if any fault is configured."""
        return self.latency_steps > 0 or self.drop_probability > 0.0 or self.freeze_at_step >= 0


class FaultStage:
    """The commands as the ship gets them: ``deliver(step, command) -> command or None``."""

    def __init__(self, config: FaultConfig) -> None:
        self.config = config
        self.dropped = 0
        self.reset()

    def reset(self) -> None:
        """Start again (a new run): empty delay line, the generator re-seeded."""
        self._rng = np.random.default_rng(self.config.seed)
        self._line: Deque[Optional[float]] = deque()
        self.dropped = 0

    def deliver(self, step: int, command: Optional[float]) -> Optional[float]:
        """Put the command answering state ``step`` (None: none was sent) into the stage and
        return the one that reaches the ship at this step (None: a miss)."""
        cfg = self.config
        lost = self._rng.random() < cfg.drop_probability   # one draw per step
        if command is not None and cfg.freeze_at_step >= 0 and step >= cfg.freeze_at_step:
            command = None
        elif command is not None and lost:
            command = None
            self.dropped += 1
        self._line.append(command)
        return self._line.popleft() if len(self._line) > cfg.latency_steps else None


__all__ = ['FaultConfig', 'FaultStage', 'MAX_LATENCY_STEPS']
