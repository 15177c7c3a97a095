"""The agent's action options (config, not code forks): absolute rudder or residual on PD-ILOS.

``mode: absolute`` (the paper, default): delta_c = a * 35 deg, a = tanh(actor) in [-1, 1].

``mode: residual`` (residual policy learning, Silver et al. 2018; Johannink et al. 2019):
delta_c = clip(delta_pd + a * residual_limit_deg, -35 deg, 35 deg), delta_pd the command of a
PD-ILOS (``kcs_guidance.controllers.PDILOSController`` with the ``pd_ilos`` parameters, its own
ILOS integral and waypoint manager) on the same state; a zero correction gives PD-ILOS's
command exactly.

The policy JSON stores the options under ``action`` (:meth:`ActionSpec.to_dict`); the training
environment (training/envs/paper_mdp.py) and :class:`kcs_drl_agent.controller.DDPGController` both map the
actor's output through :meth:`ActionSpec.rudder_rad`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from kcs_guidance.controllers import PDILOSConfig, PDILOSController
from kcs_sim.constants import RUDDER_LIMIT_RAD

ACTION_MODES: tuple[str, ...] = ("absolute", "residual")
_KEYS = ("mode", "limit_deg", "residual_limit_deg", "pd_ilos", "definition")


@dataclass(frozen=True)
class ActionSpec:
    """``mode`` (ACTION_MODES), ``residual_limit_deg`` (bound of the learned correction,
    residual mode), ``pd_ilos`` (PDILOSConfig fields of the base controller; {} = paper)."""

    mode: str = "absolute"
    residual_limit_deg: float = 10.0
    pd_ilos: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in ACTION_MODES:
            raise ValueError(f"action mode: unknown {self.mode!r}; known: {list(ACTION_MODES)}")
        if not (math.isfinite(self.residual_limit_deg) and 0 < self.residual_limit_deg <= 35):
            raise ValueError(f"action residual_limit_deg must be in (0, 35], got "
                             f"{self.residual_limit_deg!r}")
        try:
            PDILOSConfig(**dict(self.pd_ilos))
        except TypeError as exc:
            raise ValueError(f"action pd_ilos: {exc}") from None
        object.__setattr__(self, "pd_ilos", dict(self.pd_ilos))

    @property
    def residual(self) -> bool:
        return self.mode == "residual"

    def base_controller(self) -> Optional[PDILOSController]:
        """A fresh PD-ILOS of the residual mode (None in absolute mode)."""
        return PDILOSController(PDILOSConfig(**self.pd_ilos)) if self.residual else None

    def rudder_rad(self, a, base_rad=0.0, scale_rad: float = RUDDER_LIMIT_RAD):
        """Rudder command [rad] from the normalised action ``a`` (scalar or array): absolute
        ``a * scale_rad`` (the actor's action scale), residual with the base PD-ILOS command
        ``base_rad`` [rad] (see the module doc)."""
        if not self.residual:
            return a * scale_rad
        out = np.clip(base_rad + a * math.radians(self.residual_limit_deg),
                      -RUDDER_LIMIT_RAD, RUDDER_LIMIT_RAD)
        return float(out) if np.ndim(out) == 0 else out

    def to_dict(self) -> dict[str, Any]:
        if not self.residual:   # the paper's entry, as shipped
            return {"definition": "delta_c_rad = tanh(actor(obs)) * action_scale_rad",
                    "limit_deg": 35.0}
        return {"mode": self.mode, "residual_limit_deg": self.residual_limit_deg,
                "pd_ilos": dict(self.pd_ilos), "limit_deg": 35.0,
                "definition": "delta_c_rad = clip(pd_ilos(state) + tanh(actor(obs)) * "
                              "residual_limit_deg, +-limit_deg)"}

    @classmethod
    def from_dict(cls, d: Optional[dict[str, Any]]) -> "ActionSpec":
        """From a policy JSON ``action`` entry (absent or without ``mode`` = absolute);
        an unknown key is refused naming it."""
        d = dict(d or {})
        unknown = sorted(set(d) - set(_KEYS))
        if unknown:
            raise ValueError(f"action: unknown key(s) {unknown}; known: {list(_KEYS)}")
        return cls(mode=d.get("mode", "absolute"),
                   residual_limit_deg=float(d.get("residual_limit_deg", 10.0)),
                   pd_ilos=d.get("pd_ilos", {}))
