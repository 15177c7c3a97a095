"""Disturbances of the training environment: off, a fixed sea state, or randomised.

The config section ``env.sea`` (a mapping, absent or ``null`` = off = the paper's calm MDP, bit
for bit) is validated here (``kcs_common.config_io``: field and problem named):

- ``mode: fixed`` with ``sea_state: NAME`` (``kcs_sim/sea_states.yaml``): every ship in that sea;
  its gusts and tide run on each ship's episode time (:class:`kcs_sim.sea.SeaSampler`);
- ``mode: random``: per episode and ship, a constant wind (load model ``wind_model``) with a
  speed drawn uniformly from ``wind_speed_mps: [lo, hi]`` and a direction from
  ``wind_from_deg``, a current from ``current_speed_mps`` / ``current_to_deg`` and propeller
  revolutions from ``propeller_rps`` (domain randomisation; seeded by ``seed``). The ship
  starts at the steady speed of its revolutions.

:class:`ShipDisturbances` holds the per-ship values and gives the keyword inputs of
``kcs_sim.model.step_nd`` for the batch; the env calls ``reset_ship`` and ``step_inputs``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Dict, List, Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from kcs_drl_agent.observation import Disturbance
from kcs_sim import constants as c
from kcs_common.angles import wind_from_to_rad
from kcs_common.config_io import validate
from kcs_sim.model import steady_surge_nd
from kcs_sim.sea import (MAX_CURRENT_SPEED_MPS, MAX_PROPELLER_RPS, MAX_WIND_SPEED_MPS,
                         WIND_LOAD_MODELS, SeaSampler, sea_state)

Range = Annotated[List[float], Field(min_length=2, max_length=2)]   #: [lo, hi]


class SeaConfig(BaseModel):
    """The ``env.sea`` section (see the module doc)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)
    mode: Literal["off", "fixed", "random"] = "off"
    sea_state: str = "calm"
    wind_model: Literal[WIND_LOAD_MODELS] = "blendermann"      # type: ignore[valid-type]
    wind_speed_mps: Range = [0.0, 20.0]
    wind_from_deg: Range = [-180.0, 180.0]
    current_speed_mps: Range = [0.0, 1.0]
    current_to_deg: Range = [-180.0, 180.0]
    propeller_rps: Range = [c.PROP_REV_S, c.PROP_REV_S]
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _ranges(self) -> "SeaConfig":
        bounds = {"wind_speed_mps": (0.0, MAX_WIND_SPEED_MPS), "wind_from_deg": (-360.0, 360.0),
                  "current_speed_mps": (0.0, MAX_CURRENT_SPEED_MPS),
                  "current_to_deg": (-360.0, 360.0), "propeller_rps": (0.2, MAX_PROPELLER_RPS)}
        for name, (lo, hi) in bounds.items():
            a, b = getattr(self, name)
            if not lo <= a <= b <= hi:
                raise ValueError(f"{name} must be [lo, hi] with {lo:g} <= lo <= hi <= {hi:g}, "
                                 f"got [{a!r}, {b!r}]")
        if self.mode == "fixed":
            sea_state(self.sea_state)      # an unknown name is refused here, with the names
        return self


def sea_config(data: Optional[Dict[str, Any]], source: str = "env.sea") -> SeaConfig:
    """Validated :class:`SeaConfig` of an ``env.sea`` mapping (None: off)."""
    return SeaConfig() if data is None else validate(SeaConfig, data, source, "env.sea")


class ShipDisturbances:
    """Per-ship disturbances of a batch of ``n`` ships; inputs of ``step_nd``."""

    def __init__(self, cfg: SeaConfig, n: int, dt_nd: float) -> None:
        self.cfg, self.n, self.dt_s = cfg, int(n), dt_nd * c.TIME_SCALE_S
        self.rng = np.random.default_rng(cfg.seed)
        self.wind_nd, self.wind_to = np.zeros(n), np.zeros(n)
        self.cur_nd, self.cur_to = np.zeros(n), np.zeros(n)
        self.rps = np.full(n, c.PROP_REV_S)
        self.start_u_nd = np.ones(n)
        self.t_s = np.zeros(n)
        self.samplers: List[Optional[SeaSampler]] = [None] * n
        if cfg.mode == "fixed":
            sea = sea_state(cfg.sea_state)
            self.wind_model = sea.wind.model
            self.samplers = [SeaSampler(sea) for _ in range(n)]
            self.rps[:] = sea.propeller_rps
            self.start_u_nd[:] = sea.steady_u_nd
        else:
            self.wind_model = cfg.wind_model

    @property
    def on(self) -> bool:
        """False when the MDP is the paper's calm one."""
        return self.cfg.mode != "off"

    def reset_ship(self, i: int) -> float:
        """New episode of ship i; returns its start speed u' [U_des]."""
        self.t_s[i] = 0.0
        if self.samplers[i] is not None:
            self.samplers[i].reset()
            inp = self.samplers[i].inputs(0.0, self.dt_s)     # t = 0: no gust drawn yet
            self.wind_nd[i], self.wind_to[i] = inp["wind_speed_nd"], inp["wind_to_rad"]
            self.cur_nd[i], self.cur_to[i] = inp["current_speed_nd"], inp["current_to_rad"]
        elif self.cfg.mode == "random":
            u = lambda r: float(self.rng.uniform(*r))          # noqa: E731
            self.wind_nd[i] = u(self.cfg.wind_speed_mps) / c.U_DES_MPS
            self.wind_to[i] = wind_from_to_rad(math.radians(u(self.cfg.wind_from_deg)))
            self.cur_nd[i] = u(self.cfg.current_speed_mps) / c.U_DES_MPS
            self.cur_to[i] = math.radians(u(self.cfg.current_to_deg))
            self.rps[i] = u(self.cfg.propeller_rps)
            self.start_u_nd[i] = 1.0 if self.rps[i] == c.PROP_REV_S else \
                steady_surge_nd(self.rps[i])
        return float(self.start_u_nd[i])

    def step_inputs(self) -> Dict[str, Any]:
        """Keyword inputs of ``step_nd`` for the batch's next step (then advances the time)."""
        if self.samplers[0] is not None:
            for i, s in enumerate(self.samplers):
                inp = s.inputs(self.t_s[i], self.dt_s)
                self.wind_nd[i], self.wind_to[i] = inp["wind_speed_nd"], inp["wind_to_rad"]
                self.cur_nd[i], self.cur_to[i] = inp["current_speed_nd"], inp["current_to_rad"]
        self.t_s += self.dt_s
        return {"wind_speed_nd": self.wind_nd, "wind_to_rad": self.wind_to,
                "wind_model": self.wind_model, "current_speed_nd": self.cur_nd,
                "current_to_rad": self.cur_to, "propeller_rps": self.rps}

    def disturbance(self, i: int) -> Disturbance:
        """Ship i's wind and current of its last (or first) step, for the observation's onboard
        components (``kcs_drl_agent.observation.Disturbance``)."""
        return Disturbance(wind_speed_nd=float(self.wind_nd[i]), wind_to_rad=float(self.wind_to[i]),
                           current_speed_nd=float(self.cur_nd[i]),
                           current_to_rad=float(self.cur_to[i]))

    def ship_inputs(self, i: int, inputs: Dict[str, Any]) -> Dict[str, Any]:
        """Ship i's scalars of a batch's ``inputs`` (for the one-ship fallback step)."""
        return {k: (v if isinstance(v, str) else float(v[i])) for k, v in inputs.items()}
