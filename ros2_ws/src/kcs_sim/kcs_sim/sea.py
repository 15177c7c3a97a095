"""Sea states: wind (load model, mean, gusts), ocean current (with a tidal sinusoid) and the
propeller revolutions, validated; the named table ``sea_states.yaml``; per-step model inputs.

Pure Python (no rclpy). Units SI at this interface: speeds m/s, directions deg, NED, clockwise
from north. The wind is given where it comes FROM (meteorological), the current where it flows
TO (oceanographic), as the sheets and the weather / tidal tables write them.

- :class:`SeaState` (with :class:`WindSpec`, :class:`GustSpec`, :class:`CurrentSpec`): one
  description, validated with field and problem named (pydantic, strict: no strings for
  numbers, no NaN / inf, ranges checked, unknown keys refused).
- :func:`load_sea_states` / :func:`sea_state`: the named states of ``sea_states.yaml``.
- :class:`SeaSampler`: the inputs of :func:`kcs_sim.model.step_nd` for a step that starts at
  ``t_s``: the wind (mean + seeded gusts of :class:`kcs_sim.wind.WindModel`) sampled at the
  step's start, the current at the step's midpoint (the tidal sinusoid,
  V(t) = speed_mps + tidal_amplitude_mps sin(2 pi t / tidal_period_s + tidal_phase), toward
  ``to_deg``; a negative V flows the other way), both held over the step. Every consumer (the
  simulator core, the in-process runner, the training env, the evaluation) uses this sampler,
  so a lockstep ROS run and an in-process run see the same sea.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, Literal, Mapping, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

from kcs_sim import constants as c
from kcs_common.angles import wind_from_to_rad
from kcs_common.config_io import ConfigError, read_yaml_file, validate
from kcs_sim.model import PROP_RPS_MIN, steady_surge_nd
from kcs_sim.wind import GUST_MODELS, WindModel

SEA_STATES_FILE = Path(__file__).with_name("sea_states.yaml")
MAX_WIND_SPEED_MPS = 60.0        #: plausibility bound [m/s] (hurricane force is 32.7)
MAX_CURRENT_SPEED_MPS = 5.0      #: plausibility bound [m/s] (the strongest tidal races)
MAX_PROPELLER_RPS = 3.0          #: plausibility bound [rev/s] (design 1.925)
WIND_LOAD_MODELS = ("paper", "blendermann")
_STRICT = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class SeaStateError(ConfigError):
    """A sea state that cannot be used; the message names the source, field and problem."""


class GustSpec(BaseModel):
    """Gusts on the mean wind (:class:`kcs_sim.wind.WindModel`)."""

    model_config = _STRICT
    model: Literal[GUST_MODELS] = "none"              # type: ignore[valid-type]
    std_mps: Optional[float] = Field(None, ge=0.0, le=30.0)
    time_constant_s: float = Field(60.0, gt=0.0, le=1e5)
    direction_std_deg: float = Field(0.0, ge=0.0, le=90.0)
    seed: int = Field(0, ge=0, le=2 ** 31 - 1)


class WindSpec(BaseModel):
    """Wind: load model, mean speed [m/s], direction it comes FROM [deg, NED], gusts."""

    model_config = _STRICT
    model: Literal[WIND_LOAD_MODELS] = "paper"        # type: ignore[valid-type]
    speed_mps: float = Field(0.0, ge=0.0, le=MAX_WIND_SPEED_MPS)
    from_deg: float = Field(0.0, ge=-360.0, le=360.0)
    gust: GustSpec = GustSpec()

    @model_validator(mode="after")
    def _gusts_fit(self) -> "WindSpec":
        if self.gust.model == "gauss_markov" and self.gust.std_mps is None:
            raise ValueError("gust.std_mps is required for gust model 'gauss_markov'")
        if self.gust.model == "spectrum" and self.speed_mps <= 0.0:
            raise ValueError("speed_mps must be > 0 for gust model 'spectrum' (it is the U10 "
                             "of the NORSOK spectrum)")
        return self


class CurrentSpec(BaseModel):
    """Uniform current: speed [m/s] and direction it flows TO [deg, NED], tidal sinusoid."""

    model_config = _STRICT
    speed_mps: float = Field(0.0, ge=0.0, le=MAX_CURRENT_SPEED_MPS)
    to_deg: float = Field(0.0, ge=-360.0, le=360.0)
    tidal_amplitude_mps: float = Field(0.0, ge=0.0, le=MAX_CURRENT_SPEED_MPS)
    tidal_period_s: float = Field(0.0, ge=0.0, le=1e7)     # 0: no tide (M2 is 44,714 s)
    tidal_phase_deg: float = Field(0.0, ge=-360.0, le=360.0)

    @model_validator(mode="after")
    def _tide_has_a_period(self) -> "CurrentSpec":
        if self.tidal_amplitude_mps > 0.0 and not self.tidal_period_s >= 60.0:
            raise ValueError("tidal_period_s must be >= 60 s when tidal_amplitude_mps > 0")
        return self

    def speed_at(self, t_s: float) -> float:
        """Signed current speed toward ``to_deg`` at time ``t_s`` [m/s]."""
        if self.tidal_amplitude_mps == 0.0:
            return self.speed_mps
        return self.speed_mps + self.tidal_amplitude_mps * math.sin(
            2.0 * math.pi * t_s / self.tidal_period_s + math.radians(self.tidal_phase_deg))


class SeaState(BaseModel):
    """Wind, current and the propeller revolutions [rev/s] (design 1.925 = 24 kn)."""

    model_config = _STRICT
    name: str = ""
    description: str = ""
    wind: WindSpec = WindSpec()
    current: CurrentSpec = CurrentSpec()
    propeller_rps: float = Field(c.PROP_REV_S, ge=PROP_RPS_MIN, le=MAX_PROPELLER_RPS)

    @property
    def is_calm(self) -> bool:
        """True for the paper's calm sea: no wind model force, no current, design speed."""
        return self == SeaState(name=self.name, description=self.description)

    @property
    def steady_u_nd(self) -> float:
        """Steady straight-running speed through the water at ``propeller_rps`` [U_des]."""
        return 1.0 if self.propeller_rps == c.PROP_REV_S else steady_surge_nd(self.propeller_rps)

    def start_u_nd(self, scenario_u_nd: float) -> float:
        """Start speed: the scenario's at the design revolutions, else the steady speed."""
        return scenario_u_nd if self.propeller_rps == c.PROP_REV_S else self.steady_u_nd


def parse_sea_state(data: Any, source: str = "sea state", prefix: str = "") -> SeaState:
    """A :class:`SeaState` from a mapping; SeaStateError naming ``prefix``.field on failure."""
    try:
        return validate(SeaState, dict(data) if isinstance(data, Mapping) else data, source,
                        prefix)
    except ConfigError as exc:
        raise SeaStateError(exc.source, exc.field, exc.problem) from None


def load_sea_states(path: Union[str, Path] = SEA_STATES_FILE) -> Dict[str, SeaState]:
    """All named sea states of a YAML file ``{sea_states: {NAME: {...}}}``, validated."""
    src = str(path)
    try:
        data = read_yaml_file(path)
    except ConfigError as exc:
        raise SeaStateError(exc.source, exc.field, exc.problem) from None
    if not isinstance(data, Mapping) or not isinstance(data.get("sea_states"), Mapping):
        raise SeaStateError(src, "sea_states", "must be a mapping of names to sea states")
    states = {}
    for name, body in data["sea_states"].items():
        body = dict(body or {}) if isinstance(body, Mapping) else body
        if isinstance(body, dict):
            body.setdefault("name", str(name))
        states[str(name)] = parse_sea_state(body, src, f"sea_states.{name}")
    return states


def sea_state(name: str, path: Union[str, Path] = SEA_STATES_FILE) -> SeaState:
    """The named sea state; SeaStateError listing the names when it is unknown."""
    states = load_sea_states(path)
    if name not in states:
        raise SeaStateError(str(path), "sea_state",
                            f"unknown sea state {name!r}; known: {', '.join(states)}")
    return states[name]


class SeaSampler:
    """Per-step inputs of :func:`kcs_sim.model.step_nd` for one ship in ``sea``."""

    def __init__(self, sea: SeaState) -> None:
        self.sea = sea
        w, g = sea.wind, sea.wind.gust
        self._gusty = g.model != "none"
        self._wind = WindModel(
            mean_speed_mps=w.speed_mps, from_dir_rad=math.radians(w.from_deg), gust_model=g.model,
            gust_std_mps=g.std_mps, gust_time_constant_s=g.time_constant_s,
            direction_std_rad=math.radians(g.direction_std_deg), seed=g.seed) \
            if self._gusty else None
        self._steady_wind = (w.speed_mps / c.U_DES_MPS,
                             wind_from_to_rad(math.radians(w.from_deg)))
        self._to_rad = math.radians(sea.current.to_deg)

    def reset(self) -> None:
        """Restart the gusts at t = 0 (the same seeded realisation)."""
        if self._wind is not None:
            self._wind.reset()

    def inputs(self, t_s: float, dt_s: float) -> Dict[str, Any]:
        """Keyword inputs of ``step_nd`` for the step [t_s, t_s + dt_s] (SI seconds)."""
        if self._wind is None:
            vw, bw = self._steady_wind
        else:
            s = self._wind.sample(t_s)
            vw, bw = s.speed_mps / c.U_DES_MPS, wind_from_to_rad(s.from_dir_rad)
        return {"wind_speed_nd": vw, "wind_to_rad": bw, "wind_model": self.sea.wind.model,
                "current_speed_nd": self.sea.current.speed_at(t_s + 0.5 * dt_s) / c.U_DES_MPS,
                "current_to_rad": self._to_rad, "propeller_rps": self.sea.propeller_rps}


def sea_from_parameters(p: Mapping[str, Any]) -> SeaState:
    """The validated :class:`SeaState` of the disturbance node's parameter values
    (``sea_state`` a name, or empty for the wind / current / propeller values)."""
    if p['sea_state']:
        return sea_state(p['sea_state'])
    gust = {'model': p['gust_model'], 'time_constant_s': p['gust_time_constant_s'],
            'direction_std_deg': p['direction_std_deg'], 'seed': p['seed']}
    if p['gust_std_mps'] >= 0.0:
        gust['std_mps'] = p['gust_std_mps']
    return parse_sea_state({
        'wind': {'model': p['wind_model'], 'speed_mps': p['speed_mps'],
                 'from_deg': p['from_direction_deg'], 'gust': gust},
        'current': {'speed_mps': p['current_speed_mps'], 'to_deg': p['current_to_deg'],
                    'tidal_amplitude_mps': p['tidal_amplitude_mps'],
                    'tidal_period_s': p['tidal_period_s'],
                    'tidal_phase_deg': p['tidal_phase_deg']},
        'propeller_rps': p['propeller_rps']}, 'disturbance parameters')


def parameters_of(sea: SeaState) -> Dict[str, Any]:
    """The disturbance node's parameters that give ``sea`` (inverse of sea_from_parameters)."""
    w, g, cur = sea.wind, sea.wind.gust, sea.current
    return {'wind_model': w.model, 'speed_mps': w.speed_mps, 'from_direction_deg': w.from_deg,
            'gust_model': g.model, 'gust_std_mps': -1.0 if g.std_mps is None else g.std_mps,
            'gust_time_constant_s': g.time_constant_s, 'direction_std_deg': g.direction_std_deg,
            'seed': g.seed, 'current_speed_mps': cur.speed_mps, 'current_to_deg': cur.to_deg,
            'tidal_amplitude_mps': cur.tidal_amplitude_mps, 'tidal_period_s': cur.tidal_period_s,
            'tidal_phase_deg': cur.tidal_phase_deg, 'propeller_rps': sea.propeller_rps}


def to_dict(sea: SeaState) -> Dict[str, Any]:
    """A plain, YAML/JSON-ready mapping of ``sea`` (loads back with :func:`parse_sea_state`)."""
    return sea.model_dump()
