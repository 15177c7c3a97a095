"""Training run configuration: dataclasses and a strict YAML loader.

A config file (``training/configs/*.yaml``) has the sections ``env`` (:class:`env.EnvConfig`),
``ddpg`` (:class:`ddpg.DDPGConfig`, the learner core of every algorithm), ``td3`` and ``sac``
(:class:`algorithms.TD3Config`, :class:`algorithms.SACConfig`, read when the top-level
``algorithm`` is ``td3`` or ``sac``), ``validation`` (:class:`ValidationConfig`),
``controller`` (:class:`ControllerConfig`) and the run keys of :class:`TrainConfig`. Missing
keys take the defaults (the paper's values). Read and checked the project's one way
(``kcs_common.config_io``: size limit, no key twice, pydantic for keys and types); an unknown key,
a wrong type or a value the dataclass refuses is a ``ConfigError`` "file: field 'x.y': problem".
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from kcs_common.config_io import ConfigError, read_yaml_file, validate

from training.learners.twin_critic import SACConfig, TD3Config
from training.learners.ddpg import DDPGConfig
from training.envs.paper_mdp import EnvConfig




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
    (``training.evaluation.validation.selection_key``). The held-out benchmark suite is never used here.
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
    selection_rule: str = "paths_then_rms"           # or "error_and_effort", "priced_error"
    selection_rudder_weight_L_per_deg: float = 0.0   # w of error_and_effort [L per deg]

    def __post_init__(self) -> None:
        from training.evaluation.validation import check_selection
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
    algorithm: Literal["ddpg", "td3", "sac"] = "ddpg"   # the learner (training/learners/twin_critic.py)
    env: EnvConfig = field(default_factory=EnvConfig)
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)   # the learner core, every algorithm
    td3: TD3Config = field(default_factory=TD3Config)      # read when algorithm: td3
    sac: SACConfig = field(default_factory=SACConfig)      # read when algorithm: sac
    validation: ValidationConfig = field(default_factory=ValidationConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)

    def __post_init__(self) -> None:
        if self.total_steps < self.num_envs or self.num_envs < 1:
            raise ValueError("TrainConfig: need 1 <= num_envs <= total_steps")
        if self.algorithm not in ("ddpg", "td3", "sac"):
            raise ValueError(f"algorithm: unknown algorithm {self.algorithm!r} "
                             "(one of ddpg, td3, sac)")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["env"] = self.env.to_dict()
        d["ddpg"]["actor_hidden"] = list(self.ddpg.actor_hidden)
        d["ddpg"]["critic_hidden"] = list(self.ddpg.critic_hidden)
        return d


_SECTIONS = {"env": EnvConfig, "ddpg": DDPGConfig, "td3": TD3Config, "sac": SACConfig,
             "validation": ValidationConfig,
             "controller": ControllerConfig}
MAX_CONFIG_BYTES = 256 * 1024      #: largest training config file read [bytes]


def _field_types(cls) -> dict[str, tuple[Any, Any]]:
    """(type, default) of each dataclass field, for the pydantic model of a section."""
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out[f.name] = (hints[f.name], default)
    return out


def _file_model():
    """The pydantic model of a config file: the dataclasses' fields and types, no other key
    (the dataclasses stay the one definition; their ``__post_init__`` checks the values)."""
    from pydantic import ConfigDict, create_model

    cfg = ConfigDict(extra="forbid")
    sections = {name: create_model(cls.__name__ + "Section", __config__=cfg,
                                   **_field_types(cls)) for name, cls in _SECTIONS.items()}
    top = {k: v for k, v in _field_types(TrainConfig).items() if k not in _SECTIONS}
    top.update({name: (model, model()) for name, model in sections.items()})
    return create_model("TrainConfigFile", __config__=cfg, **top)


def _value_error(source: str, section: str, cls, text: str) -> ConfigError:
    """A dataclass's refusal as a ConfigError; "field: problem" names the field itself."""
    head, _, rest = text.partition(": ")
    if rest and head in {f.name for f in dataclasses.fields(cls)}:
        return ConfigError(source, f"{section}.{head}", rest)
    return ConfigError(source, section, text)


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> TrainConfig:
    """TrainConfig from a nested dict (as read from YAML); ConfigError ``file: field:
    problem`` (``kcs_common.config_io``) for an unknown key, a wrong type or a bad value."""
    parsed = validate(_file_model(), {} if data is None else data, source)
    values = parsed.model_dump()
    sections = {}
    for name, cls in _SECTIONS.items():
        try:
            sections[name] = cls(**values.pop(name))
        except (TypeError, ValueError) as exc:
            raise _value_error(source, name, cls, str(exc)) from None
    try:
        return TrainConfig(**values, **sections)
    except (TypeError, ValueError) as exc:
        raise ConfigError(source, "<top level>", str(exc)) from None


def load_config(path: str | Path) -> TrainConfig:
    """Read a YAML config file (at most MAX_CONFIG_BYTES, no key twice); ConfigError naming
    the file, the field and the problem."""
    return config_from_dict(read_yaml_file(path, MAX_CONFIG_BYTES), str(path))


def noise_sigma_deg(cfg: TrainConfig) -> float:
    """Exploration noise in degrees, for the log (0.0698 rad = 4.0 deg)."""
    return math.degrees(cfg.ddpg.noise_sigma_rad)
