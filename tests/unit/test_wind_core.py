"""Wind-field core (kcs_sim.wind): constant wind, Gauss-Markov statistics, NORSOK spectrum."""

import math

import numpy as np
import pytest

from kcs_sim.constants import U_DES_MPS
from kcs_sim.wind import WindModel, norsok_spectrum


def _speeds(model: WindModel, dt_s: float, n: int) -> np.ndarray:
    return np.array([model.step(dt_s).speed_mps for _ in range(n)])


def test_none_is_constant():
    w = WindModel(mean_speed_mps=12.0, from_dir_rad=math.radians(30.0))
    samples = [w.step(1.0) for _ in range(50)] + [w.sample(1e4)]
    assert all(s.speed_mps == 12.0 for s in samples)
    assert all(s.from_dir_rad == pytest.approx(math.radians(30.0)) for s in samples)
    assert samples[-1].t_s == 1e4


def test_to_model_converts_units_and_from_to():
    s = WindModel(mean_speed_mps=10.0, from_dir_rad=0.0).sample(0.0)   # a northerly
    speed_nd, to_rad = s.to_model()
    assert speed_nd == pytest.approx(10.0 / U_DES_MPS)
    assert to_rad == pytest.approx(-math.pi)                           # blows towards south


@pytest.mark.parametrize("model", ["gauss_markov", "spectrum"])
def test_seeded_reproducibility(model):
    kw = dict(mean_speed_mps=15.0, from_dir_rad=1.0, gust_model=model, gust_std_mps=2.0,
              direction_std_rad=0.05)
    a = WindModel(seed=7, **kw)
    b = WindModel(seed=7, **kw)
    sa = [(a.step(0.5).speed_mps, a.sample(a.time_s).from_dir_rad) for _ in range(200)]
    sb = [(b.step(0.5).speed_mps, b.sample(b.time_s).from_dir_rad) for _ in range(200)]
    assert sa == sb
    c = WindModel(seed=8, **kw)
    assert [c.step(0.5).speed_mps for _ in range(200)] != [s for s, _ in sa]
    a.reset()
    assert [a.step(0.5).speed_mps for _ in range(200)] == [s for s, _ in sa]


def test_gauss_markov_std_and_correlation_time():
    sigma, tau, dt = 2.0, 20.0, 1.0
    w = WindModel(mean_speed_mps=20.0, gust_model="gauss_markov", gust_std_mps=sigma,
                  gust_time_constant_s=tau, seed=1)
    g = _speeds(w, dt, 200_000) - 20.0
    assert np.mean(g) == pytest.approx(0.0, abs=0.1)
    assert np.std(g) == pytest.approx(sigma, rel=0.05)
    rho1 = np.corrcoef(g[:-1], g[1:])[0, 1]
    assert -dt / math.log(rho1) == pytest.approx(tau, rel=0.05)      # correlation time
    lag = int(tau / dt)
    assert np.corrcoef(g[:-lag], g[lag:])[0, 1] == pytest.approx(math.exp(-1.0), abs=0.03)


def test_gauss_markov_discretisation_is_exact_for_any_step():
    # the stationary standard deviation does not depend on the step (exact discretisation)
    for dt in (0.2, 15.0):
        w = WindModel(mean_speed_mps=30.0, gust_model="gauss_markov", gust_std_mps=3.0,
                      gust_time_constant_s=5.0, seed=2)
        assert np.std(_speeds(w, dt, 40_000)) == pytest.approx(3.0, rel=0.05)


def test_direction_gusts():
    w = WindModel(mean_speed_mps=10.0, from_dir_rad=0.5, gust_model="gauss_markov",
                  gust_std_mps=0.0, direction_std_rad=0.1, gust_time_constant_s=10.0, seed=4)
    d = np.array([w.step(2.0).from_dir_rad for _ in range(50_000)])
    assert np.mean(d) == pytest.approx(0.5, abs=0.01)
    assert np.std(d) == pytest.approx(0.1, rel=0.05)


def test_speed_is_never_negative():
    w = WindModel(mean_speed_mps=1.0, gust_model="gauss_markov", gust_std_mps=3.0, seed=5)
    s = _speeds(w, 1.0, 5000)
    assert np.min(s) == 0.0 and np.max(s) > 1.0


def test_spectrum_model_statistics_and_time_function():
    w = WindModel(mean_speed_mps=15.0, gust_model="spectrum", seed=3)
    std = w.spectrum_std_mps
    assert 0.5 < std < 3.0                                   # a few per cent turbulence
    s = _speeds(w, 1.0, 60_000)
    assert np.mean(s) == pytest.approx(15.0, abs=0.3)
    assert np.std(s) == pytest.approx(std, rel=0.1)
    # with no direction gusts the spectrum wind is a pure function of time
    a = WindModel(mean_speed_mps=15.0, gust_model="spectrum", seed=3)
    assert a.sample(123.4).speed_mps == WindModel(mean_speed_mps=15.0, gust_model="spectrum",
                                                  seed=3).sample(123.4).speed_mps
    scaled = WindModel(mean_speed_mps=15.0, gust_model="spectrum", gust_std_mps=1.5, seed=3)
    assert scaled.spectrum_std_mps == pytest.approx(1.5)


def test_norsok_spectrum_shape():
    f = np.geomspace(1e-4, 1e4, 400)
    s = norsok_spectrum(f, 10.0)
    assert np.all(np.diff(s) < 0.0)
    # low-frequency plateau 320 (m/s)^2/Hz at U10 = z = 10 m (reached slowly: n = 0.468)
    assert norsok_spectrum(np.array([1e-10]), 10.0)[0] == pytest.approx(320.0, rel=0.01)
    slope = math.log(s[-1] / s[-2]) / math.log(f[-1] / f[-2])
    assert slope == pytest.approx(-5.0 / 3.0, abs=0.01)      # Kolmogorov f^(-5/3) tail


@pytest.mark.parametrize("kwargs, name", [
    (dict(mean_speed_mps=-1.0), "mean_speed_mps"),
    (dict(mean_speed_mps=float("nan")), "mean_speed_mps"),
    (dict(from_dir_rad=float("inf")), "from_dir_rad"),
    (dict(gust_model="weibull"), "gust_model"),
    (dict(gust_model="gauss_markov"), "gust_std_mps"),
    (dict(gust_model="gauss_markov", gust_std_mps=-0.5), "gust_std_mps"),
    (dict(gust_model="gauss_markov", gust_std_mps=1.0, gust_time_constant_s=0.0),
     "gust_time_constant_s"),
    (dict(direction_std_rad=-0.1), "direction_std_rad"),
    (dict(seed=-3), "seed"),
    (dict(gust_model="spectrum", mean_speed_mps=0.0), "mean_speed_mps"),
    (dict(mean_speed_mps=5.0, gust_model="spectrum", spectrum_components=0),
     "spectrum_components"),
    (dict(mean_speed_mps=5.0, gust_model="spectrum", spectrum_f_max_hz=1e-4),
     "spectrum_f_max_hz"),
])
def test_parameter_validation_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        WindModel(**kwargs)


def test_time_cannot_go_backwards():
    w = WindModel(mean_speed_mps=5.0)
    w.sample(10.0)
    with pytest.raises(ValueError, match="t_s"):
        w.sample(9.0)
    with pytest.raises(ValueError, match="dt_s"):
        w.step(-1.0)
    w.reset()
    assert w.time_s == 0.0
