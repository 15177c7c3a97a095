"""Wind-field core for the wind node: mean wind plus gusts, no ROS.

Speeds in m/s, times in s, directions in rad in NED (clockwise from north). ``from_dir_rad`` is
the direction the wind comes FROM (weather-report convention); :meth:`WindSample.to_model`
converts a sample to the model's inputs (V_w / U_des and the direction the air moves TO).

Gust models (``gust_model``):

- ``"none"``: constant wind; the gust parameters are validated but not used.
- ``"gauss_markov"``: first-order Gauss-Markov speed gust g, dg/dt = -g / T + w, stationary
  standard deviation ``gust_std_mps`` and correlation time ``gust_time_constant_s`` (the
  autocorrelation is exp(-tau / T)), advanced with its exact discretisation
  g(t + dt) = phi g(t) + sigma sqrt(1 - phi^2) xi, phi = exp(-dt / T), xi ~ N(0, 1). It starts
  from the stationary distribution.
- ``"spectrum"``: a sum of random-phase cosines of the NORSOK (NPD, Froya) wind spectrum
  (NORSOK N-003 / ISO 19901-1), S(f) = 320 (U10/10)^2 (z/10)^0.45 / (1 + f~^n)^(5/(3n)),
  f~ = 172 f (z/10)^(2/3) (U10/10)^(-3/4), n = 0.468, S in (m/s)^2 / Hz, with
  U10 = ``mean_speed_mps`` and z = ``spectrum_height_m``. ``spectrum_components`` log-spaced
  bins over [``spectrum_f_min_hz``, ``spectrum_f_max_hz``], one cosine per bin at a seeded
  random frequency inside the bin with amplitude sqrt(2 S(f) df). ``gust_std_mps``, when given,
  rescales the amplitudes to that standard deviation (the spectral shape is kept).

With ``direction_std_rad`` > 0 the direction also varies, as a Gauss-Markov process with the
same time constant (gauss_markov and spectrum models). The speed is clipped at 0, which biases
the mean upwards when the gust standard deviation is not small against the mean speed.
Everything random comes from one seeded ``numpy.random.Generator``; ``reset(seed)`` restarts
the same realisation.
"""

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from kcs_common.angles import ssa, wind_from_to_rad
from kcs_sim.constants import U_DES_MPS

GUST_MODELS = ("none", "gauss_markov", "spectrum")
NORSOK_N = 0.468


@dataclass(frozen=True)
class WindSample:
    """The wind at one instant: ``speed_mps`` >= 0, ``from_dir_rad`` in [-pi, pi) (NED)."""

    t_s: float
    speed_mps: float
    from_dir_rad: float

    def to_model(self) -> Tuple[float, float]:
        """(wind_speed_nd, wind_to_rad) as :func:`kcs_sim.model.step_nd` takes them."""
        return self.speed_mps / U_DES_MPS, wind_from_to_rad(self.from_dir_rad)


def norsok_spectrum(f_hz: np.ndarray, u10_mps: float, height_m: float = 10.0) -> np.ndarray:
    """NORSOK (NPD) wind spectrum S(f) [(m/s)^2 / Hz] at frequencies f_hz > 0."""
    f = np.asarray(f_hz, dtype=float)
    f_tilde = 172.0 * f * (height_m / 10.0) ** (2.0 / 3.0) * (u10_mps / 10.0) ** -0.75
    return (320.0 * (u10_mps / 10.0) ** 2 * (height_m / 10.0) ** 0.45
            / (1.0 + f_tilde ** NORSOK_N) ** (5.0 / (3.0 * NORSOK_N)))


def _finite(name: str, value: float, minimum: Optional[float] = None,
            strict: bool = False) -> float:
    """``value`` as float after checking it is finite (and >= or > minimum)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if minimum is not None and (x <= minimum if strict else x < minimum):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum}, got {value!r}")
    return x


def _check_seed(seed: Optional[int]) -> Optional[int]:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be None or an integer >= 0, got {seed!r}")
    return int(seed)


class WindModel:
    """Mean wind plus a seeded gust process; ``sample(t_s)`` / ``step(dt_s)`` give the wind."""

    def __init__(self, mean_speed_mps: float = 0.0, from_dir_rad: float = 0.0,
                 gust_model: str = "none", gust_std_mps: Optional[float] = None,
                 gust_time_constant_s: float = 60.0, direction_std_rad: float = 0.0,
                 seed: Optional[int] = None, spectrum_height_m: float = 10.0,
                 spectrum_components: int = 200, spectrum_f_min_hz: float = 1e-3,
                 spectrum_f_max_hz: float = 0.5) -> None:
        if gust_model not in GUST_MODELS:
            raise ValueError(f"gust_model must be one of {GUST_MODELS}, got {gust_model!r}")
        self.gust_model = gust_model
        self.mean_speed_mps = _finite("mean_speed_mps", mean_speed_mps, 0.0)
        self.from_dir_rad = ssa(_finite("from_dir_rad", from_dir_rad))
        if gust_std_mps is None:
            if gust_model == "gauss_markov":
                raise ValueError("gust_std_mps is required for gust_model 'gauss_markov'")
            self.gust_std_mps = None
        else:
            self.gust_std_mps = _finite("gust_std_mps", gust_std_mps, 0.0)
        self.gust_time_constant_s = _finite("gust_time_constant_s", gust_time_constant_s, 0.0,
                                            strict=True)
        self.direction_std_rad = _finite("direction_std_rad", direction_std_rad, 0.0)
        self.seed = _check_seed(seed)
        self.spectrum_height_m = _finite("spectrum_height_m", spectrum_height_m, 0.0, strict=True)
        if (isinstance(spectrum_components, bool)
                or not isinstance(spectrum_components, (int, np.integer))
                or spectrum_components < 1):
            raise ValueError(
                f"spectrum_components must be an integer >= 1, got {spectrum_components!r}")
        self.spectrum_components = int(spectrum_components)
        self.spectrum_f_min_hz = _finite("spectrum_f_min_hz", spectrum_f_min_hz, 0.0, strict=True)
        self.spectrum_f_max_hz = _finite("spectrum_f_max_hz", spectrum_f_max_hz,
                                         self.spectrum_f_min_hz, strict=True)
        if gust_model == "spectrum" and self.mean_speed_mps <= 0.0:
            raise ValueError("mean_speed_mps must be > 0 for gust_model 'spectrum' (it is the "
                             "U10 of the NORSOK spectrum)")
        self.reset(self.seed)

    # --- state ---------------------------------------------------------------------------
    def reset(self, seed: Optional[int] = None) -> None:
        """Restart at t = 0 with a new seeded generator (``seed`` None: the constructor's)."""
        if seed is not None:
            self.seed = _check_seed(seed)
        self._rng = np.random.default_rng(self.seed)
        self._t_s = 0.0
        self._gust_mps = 0.0
        if self.gust_model == "gauss_markov":   # stationary start
            self._gust_mps = self.gust_std_mps * self._rng.standard_normal()
        self._dir_gust_rad = (self.direction_std_rad * self._rng.standard_normal()
                              if self.gust_model != "none" else 0.0)
        if self.gust_model == "spectrum":
            self._init_spectrum()

    def _init_spectrum(self) -> None:
        edges = np.geomspace(self.spectrum_f_min_hz, self.spectrum_f_max_hz,
                             self.spectrum_components + 1)
        df = np.diff(edges)
        f = edges[:-1] + df * self._rng.random(self.spectrum_components)
        amp = np.sqrt(2.0 * norsok_spectrum(f, self.mean_speed_mps, self.spectrum_height_m) * df)
        if self.gust_std_mps is not None:
            own_std = math.sqrt(0.5 * float(np.sum(amp * amp)))
            amp *= self.gust_std_mps / own_std
        self._omega = 2.0 * math.pi * f
        self._amp = amp
        self._phase = 2.0 * math.pi * self._rng.random(self.spectrum_components)

    @property
    def time_s(self) -> float:
        """Time of the last sample [s] (0 after reset)."""
        return self._t_s

    @property
    def spectrum_std_mps(self) -> float:
        """Standard deviation of the spectrum model's gust, sqrt(sum a_i^2 / 2) [m/s]."""
        if self.gust_model != "spectrum":
            raise ValueError("spectrum_std_mps is only defined for gust_model 'spectrum'")
        return math.sqrt(0.5 * float(np.sum(self._amp * self._amp)))

    # --- sampling ------------------------------------------------------------------------
    def sample(self, t_s: float) -> WindSample:
        """The wind at time ``t_s`` [s] (>= the previous sample's time; advances the state)."""
        t = _finite("t_s", t_s)
        dt = t - self._t_s
        if dt < 0.0:
            raise ValueError(f"t_s = {t} is before the previous sample at {self._t_s} s; "
                             "time cannot go backwards (call reset())")
        if dt > 0.0 and self.gust_model != "none":
            phi = math.exp(-dt / self.gust_time_constant_s)
            k = math.sqrt(max(0.0, 1.0 - phi * phi))
            if self.gust_model == "gauss_markov":
                self._gust_mps = (phi * self._gust_mps
                                  + self.gust_std_mps * k * self._rng.standard_normal())
            if self.direction_std_rad > 0.0:
                self._dir_gust_rad = (phi * self._dir_gust_rad
                                      + self.direction_std_rad * k * self._rng.standard_normal())
        self._t_s = t
        if self.gust_model == "spectrum":
            gust = float(np.dot(self._amp, np.cos(self._omega * t + self._phase)))
        else:
            gust = self._gust_mps
        return WindSample(t_s=t, speed_mps=max(0.0, self.mean_speed_mps + gust),
                          from_dir_rad=ssa(self.from_dir_rad + self._dir_gust_rad))

    def step(self, dt_s: float) -> WindSample:
        """Advance by ``dt_s`` >= 0 [s] and return the wind then."""
        dt = _finite("dt_s", dt_s, 0.0)
        return self.sample(self._t_s + dt)


def wind_model_from_parameters(p: dict) -> WindModel:
    """The :class:`WindModel` of the wind node's parameter values (``speed_mps``,
    ``from_direction_deg`` FROM, NED [deg], ``gust_model``, ``gust_std_mps`` (0 with
    ``spectrum``: the NORSOK level), ``gust_time_constant_s``, ``direction_std_deg``, ``seed``).

    Raises ValueError naming the field (e.g. a spectrum without mean wind)."""
    gust_std = p["gust_std_mps"]
    if p["gust_model"] == "none" or (p["gust_model"] == "spectrum" and gust_std == 0.0):
        gust_std = None
    return WindModel(mean_speed_mps=p["speed_mps"],
                     from_dir_rad=math.radians(p["from_direction_deg"]),
                     gust_model=p["gust_model"], gust_std_mps=gust_std,
                     gust_time_constant_s=p["gust_time_constant_s"],
                     direction_std_rad=math.radians(p["direction_std_deg"]), seed=p["seed"])
