"""Training run configuration: dataclasses and a strict YAML loader.

A config file (``training/configs/*.yaml``) has the sections ``env`` (:class:`env.EnvConfig`),
``ddpg`` (:class:`ddpg.DDPGConfig`), ``validation`` (:class:`ValidationConfig`),
``controller`` (:class:`ControllerConfig`) and the run keys of :class:`TrainConfig`. Missing
keys take the defaults (the paper's values); an unknown key is an error naming the file.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from training.ddpg import DDPGConfig
from training.env import EnvConfig


class ConfigError(ValueError):
    """A config file that cannot be used; the message names the file and the key."""


@dataclass
class ValidationConfig:
    """Checkpoint selection on seeded random multi-waypoint paths (never the paper's cases).

    Every ``interval_steps`` env steps the deterministic actor runs ``n_paths`` random paths
    (``n_waypoints`` each, segments ``segment_min_L``..``segment_max_L`` long, turns up to
    ``max_turn_deg``) through ``kcs_guidance.runner.run_closed_loop`` and ``n_episodes``
    random single-waypoint episodes of the training MDP. A snapshot qualifies when its
    single-waypoint success rate is at least ``min_success``; qualifying snapshots are ranked
    by the number of paths completed (more is better), then by the mean RMS cross-track
    error over the paths (lower is better); with ``selection_rule: error_and_effort`` by that
    error plus ``selection_rudder_weight_L_per_deg`` times the mean |rudder| [deg]
    (``training.validation.selection_key``). The held-out benchmark suite is never used here.
    """

    interval_steps: int = 40_000
    seed: int = 20240
    n_paths: int = 8
    n_waypoints: int = 6
    segment_min_L: float = 5.0
    segment_max_L: float = 10.0
    max_turn_deg: float = 60.0
    n_episodes: int = 100
    min_success: float = 0.98
    start_after_steps: int = 200_000
    keep_snapshots: bool = True          # actor of every validation in snapshots/ (18 kB each)
    selection_rule: str = "paths_then_rms"           # or "error_and_effort"
    selection_rudder_weight_L_per_deg: float = 0.0   # w of error_and_effort [L per deg]

    def __post_init__(self) -> None:
        from training.validation import check_selection
        check_selection(self.selection_rule, self.selection_rudder_weight_L_per_deg)


@dataclass
class ControllerConfig:
    """How the trained actor follows a multi-waypoint path (DDPGController)."""

    switch_radius_L: float = 1.0     # circle of acceptance, intermediate waypoints (ours)
    final_radius_L: float = 0.5      # last waypoint (paper's success region)


@dataclass
class TrainConfig:
    """One training run; ``total_steps`` counts environment transitions (all ships)."""

    name: str = "ddpg_paper"
    seed: int = 0
    total_steps: int = 1_280_000
    num_envs: int = 16                   # ships stepped together (batched model)
    log_interval_steps: int = 10_000
    checkpoint_interval_steps: int = 160_000
    lock_check_after_steps: int = 100_000
    lock_saturation_frac: float = 0.9    # share of |tanh| > 0.99 that, with 0 % success, flags
    stop_on_lock: bool = False
    env: EnvConfig = field(default_factory=EnvConfig)
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)
    validation: ValidationConfig = field(default_factory=ValidationConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)

    def __post_init__(self) -> None:
        if self.total_steps < self.num_envs or self.num_envs < 1:
            raise ValueError("TrainConfig: need 1 <= num_envs <= total_steps")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["env"] = self.env.to_dict()
        d["ddpg"]["actor_hidden"] = list(self.ddpg.actor_hidden)
        d["ddpg"]["critic_hidden"] = list(self.ddpg.critic_hidden)
        return d


_SECTIONS = {"env": EnvConfig, "ddpg": DDPGConfig, "validation": ValidationConfig,
             "controller": ControllerConfig}


def _build(cls, data: dict[str, Any], where: str):
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(names)}")
    try:
        return cls(**data)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> TrainConfig:
    """TrainConfig from a nested dict (as read from YAML)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: top level must be a mapping")
    top = {}
    for key, value in data.items():
        if key in _SECTIONS:
            if not isinstance(value, dict):
                raise ConfigError(f"{source}: section '{key}' must be a mapping")
            top[key] = _build(_SECTIONS[key], value, f"{source} [{key}]")
        else:
            top[key] = value
    return _build(TrainConfig, top, source)


def load_config(path: str | Path) -> TrainConfig:
    """Read a YAML config file; raise ConfigError naming the file on any problem."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{p}: cannot read config ({exc})") from exc
    return config_from_dict(data, str(p))


def noise_sigma_deg(cfg: TrainConfig) -> float:
    """Exploration noise in degrees, for the log (0.0698 rad = 4.0 deg)."""
    return math.degrees(cfg.ddpg.noise_sigma_rad)
