"""Model core with disturbances: paper model bit for bit, reference derivative, current,
Blendermann wind loads, relative air velocity, propeller revolutions."""
import hashlib
import json
import math
import pathlib

import numpy as np
import pytest

from kcs_sim import constants as c
from kcs_sim import model_reference as ref
from kcs_sim.model import (PSI, U, V, X, Y, derivative_nd, initial_state, steady_surge_nd,
                           step_nd, wind_force_nd)

GOLDEN = pathlib.Path(__file__).resolve().parents[1] / "data" / "paper_model_golden.json"


def _golden_cases():
    """The trajectories of the golden file (same code that wrote it, see its 'about')."""
    out = {}
    rng = np.random.default_rng(7)
    for name, (dc, vw, bw) in {"turn35": (math.radians(35), 0.0, 0.0),
                               "turn-20_wind": (-math.radians(20), 1.2, 1.0),
                               "straight_beam": (0.0, 1.62, math.pi / 2),
                               "head": (0.05, 0.8, math.pi)}.items():
        s = initial_state()
        traj = []
        for k in range(300):
            s = step_nd(s, dc if k % 40 < 20 else -dc, 0.3, vw, bw, 3)
            traj.append(s)
        out[name] = [float(x).hex() for x in np.concatenate(traj)]
    for n in (5, 200):
        s = np.tile(initial_state(), (n, 1))
        dcs = rng.uniform(-0.6, 0.6, n)
        vws = rng.uniform(0, 1.5, n)
        bws = rng.uniform(-3, 3, n)
        for _ in range(100):
            s = step_nd(s, dcs, 0.3, vws, bws, 3)
        out[f"batch{n}"] = [float(x).hex() for x in s.ravel()]
    st = np.array([[1.0, 0.05, -0.01, 0.0, 0.0, 0.3, 0.1],
                   [0.7, -0.1, 0.02, 1.0, 2.0, -2.0, -0.4]])
    out["deriv"] = [float(x).hex() for x in derivative_nd(
        st, np.array([0.2, -0.5]), np.array([0.0, 1.1]), np.array([0.0, 2.0])).ravel()]
    return out


@pytest.mark.slow
def test_paper_model_reproduces_the_trajectories_before_issue_10_bit_for_bit():
    golden = json.loads(GOLDEN.read_text())["digests"]
    got = {k: hashlib.sha256(",".join(v).encode()).hexdigest() for k, v in _golden_cases().items()}
    assert got == golden


STATES = [np.array([1.0, 0.05, -0.01, 0.0, 0.0, 0.3, 0.1]),
          np.array([0.7, -0.1, 0.02, 1.0, 2.0, -2.0, -0.4]),
          np.array([0.45, 0.02, 0.05, -3.0, 1.0, 2.9, 0.6]),
          np.array([1.1, -0.2, -0.08, 0.0, 0.0, -0.7, -0.3])]


@pytest.mark.parametrize("model", ["paper", "blendermann"])
@pytest.mark.parametrize("k", range(len(STATES)))
def test_fast_kernel_equals_the_plain_reference(model, k):
    rng = np.random.default_rng(k)
    for _ in range(10):
        kw = dict(wind_speed_nd=float(rng.uniform(0, 1.7)), wind_to_rad=float(rng.uniform(-3, 3)),
                  current_speed_nd=float(rng.uniform(-0.1, 0.15)),
                  current_to_rad=float(rng.uniform(-3, 3)),
                  propeller_rps=float(rng.uniform(0.6, 2.2)))
        dc = float(rng.uniform(-0.8, 0.8))
        fast = derivative_nd(STATES[k], dc, kw["wind_speed_nd"], kw["wind_to_rad"],
                             wind_model=model, current_speed_nd=kw["current_speed_nd"],
                             current_to_rad=kw["current_to_rad"],
                             propeller_rps=kw["propeller_rps"])
        slow = ref.derivative(STATES[k], dc, kw["wind_speed_nd"], kw["wind_to_rad"], model,
                              kw["current_speed_nd"], kw["current_to_rad"], kw["propeller_rps"])
        np.testing.assert_allclose(fast, slow, rtol=1e-11, atol=1e-13)


def test_uniform_current_adds_its_displacement_and_leaves_the_motion_through_water():
    vc, to = 0.5 / c.U_DES_MPS, math.radians(60.0)
    calm = cur = initial_state(psi_rad=0.4)
    t = 0.0
    for k in range(400):
        rudder = math.radians(20.0 if (k // 50) % 2 else -15.0)
        calm = step_nd(calm, rudder)
        cur = step_nd(cur, rudder, current_speed_nd=vc, current_to_rad=to)
        t += 0.3
        for i in (U, V, 2, PSI, 6):
            assert cur[i] == calm[i]          # the motion through the water is unchanged
    assert cur[X] == pytest.approx(calm[X] + vc * math.cos(to) * t, abs=1e-9)
    assert cur[Y] == pytest.approx(calm[Y] + vc * math.sin(to) * t, abs=1e-9)


@pytest.mark.parametrize("model", ["paper", "blendermann"])
def test_no_wind_force_when_the_ship_moves_with_the_air(model):
    s = initial_state(u_nd=0.8, psi_rad=0.7)
    s[V] = 0.05
    # the ship's velocity over ground = through the water (rotated) + current
    cur, cur_to = 0.04, -1.0
    ground_n = s[U] * math.cos(s[PSI]) - s[V] * math.sin(s[PSI]) + cur * math.cos(cur_to)
    ground_e = s[U] * math.sin(s[PSI]) + s[V] * math.cos(s[PSI]) + cur * math.sin(cur_to)
    wind, wind_to = math.hypot(ground_n, ground_e), math.atan2(ground_e, ground_n)
    with_air = derivative_nd(s, 0.1, wind, wind_to, wind_model=model, current_speed_nd=cur,
                             current_to_rad=cur_to)
    # reference with no wind force at all: the paper model at zero wind speed
    no_force = derivative_nd(s, 0.1, 0.0, 0.0, current_speed_nd=cur, current_to_rad=cur_to)
    np.testing.assert_allclose(with_air, no_force, rtol=0, atol=1e-15)
    assert wind_force_nd(0.0, 0.0, model) == (0.0, 0.0, 0.0)


def test_blendermann_still_air_resists_the_ship_own_motion():
    s = initial_state()
    calm = derivative_nd(s, 0.0)
    bl = derivative_nd(s, 0.0, wind_model="blendermann")
    assert bl[U] < calm[U]


def _sheet_coefficients(gamma_deg):
    """Blendermann 1994 coefficients, the sheet's formula, written anew here."""
    g = math.radians(gamma_deg)
    cdt, cdl_af, delta = 0.90, 0.55, 0.40           # container ship, loaded
    af, al, sl, loa = 869.116, 4553.6, -1.9863404778636682, 243.0
    cdl = cdl_af * af / al
    den = 1 - 0.5 * delta * (1 - cdl / cdt) * math.sin(2 * g) ** 2
    cy = cdt * math.sin(g) / den
    return -cdl_af * math.cos(g) / den, cy, (sl / loa - 0.18 * (g - math.pi / 2)) * cy


@pytest.mark.parametrize("gamma_deg", [0, 30, 60, 90, 120, 150, 180])
def test_blendermann_coefficients_equal_the_sheet(gamma_deg):
    vr = 1.3
    g = math.radians(gamma_deg)
    # relative air: ship over ground minus wind, body frame; gamma_r = atan2(-v_rw, u_rw)
    x, y, n = wind_force_nd(vr * math.cos(g), -vr * math.sin(g), "blendermann")
    k = c.RHO_AIR_KGPM3 / c.RHO_WATER_KGPM3 * vr ** 2 / (c.L_M * c.DRAFT_M)
    cx, cy, cn = _sheet_coefficients(gamma_deg)
    assert x == pytest.approx(k * c.KCS_WIND_AF_M2 * cx, rel=1e-12, abs=1e-15)
    assert y == pytest.approx(k * c.KCS_WIND_AL_M2 * cy, rel=1e-12, abs=1e-15)
    assert n == pytest.approx(k * c.KCS_WIND_AL_M2 * c.KCS_LOA_M / c.L_M * cn, rel=1e-12,
                              abs=1e-15)
    assert ref.blendermann_coefficients(g) == pytest.approx((cx, cy, cn), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("model", ["paper", "blendermann"])
def test_wind_force_is_even_in_x_odd_in_y_n_and_square_in_speed(model):
    for g in np.radians([5.0, 30.0, 75.0, 90.0, 110.0, 160.0]):
        u, v = math.cos(g), -math.sin(g)
        xp, yp, np_ = wind_force_nd(u, v, model)
        xm, ym, nm = wind_force_nd(u, -v, model)          # the mirror angle -gamma
        assert xm == pytest.approx(xp, rel=1e-13)
        assert ym == pytest.approx(-yp, rel=1e-13)
        assert nm == pytest.approx(-np_, rel=1e-13)
        x3, y3, n3 = wind_force_nd(3.0 * u, 3.0 * v, model)
        assert (x3, y3, n3) == pytest.approx((9 * xp, 9 * yp, 9 * np_), rel=1e-12)


def test_beam_wind_of_the_loaded_container_ship_exceeds_the_hull_windage():
    # the paper's lateral area is the hull's freeboard only (1:75.5 model, 1,887 m^2 full
    # scale); the deck stacks more than double it (A_L = 4,554 m^2, CD_t = 0.9)
    _, y_paper, _ = wind_force_nd(0.0, 1.0, "paper")
    _, y_bl, _ = wind_force_nd(0.0, 1.0, "blendermann")
    assert 2.0 < y_bl / y_paper < 2.5


def test_slow_propeller_gives_a_slow_steady_speed():
    assert steady_surge_nd() == pytest.approx(1.0, abs=1e-3)
    slow = steady_surge_nd(0.8)
    assert 0.35 < slow < 0.48                       # about 8.5 to 11.5 kn
    s = initial_state(u_nd=slow)
    for _ in range(200):
        s = step_nd(s, 0.0, propeller_rps=0.8)
    assert s[U] == pytest.approx(slow, abs=1e-6)


def test_batch_with_disturbances_equals_single_ships():
    rng = np.random.default_rng(3)
    n = 6
    states = np.tile(initial_state(), (n, 1))
    kw = dict(current_speed_nd=rng.uniform(0, 0.1, n), current_to_rad=rng.uniform(-3, 3, n),
              propeller_rps=rng.uniform(0.8, 2.0, n))
    dc, vw, bw = rng.uniform(-0.5, 0.5, n), rng.uniform(0, 1.5, n), rng.uniform(-3, 3, n)
    singles = [states[i].copy() for i in range(n)]
    for _ in range(30):
        states = step_nd(states, dc, 0.3, vw, bw, wind_model="blendermann", **kw)
        singles = [step_nd(singles[i], float(dc[i]), 0.3, float(vw[i]), float(bw[i]),
                           wind_model="blendermann",
                           **{k: float(v[i]) for k, v in kw.items()}) for i in range(n)]
    assert np.array_equal(states, np.array(singles))


@pytest.mark.parametrize("kwargs, field", [
    ({"wind_model": "isherwood"}, "wind_model"),
    ({"current_speed_nd": float("nan")}, "current_speed_nd"),
    ({"current_to_rad": float("inf")}, "current_to_rad"),
    ({"propeller_rps": 0.0}, "propeller_rps"),
    ({"propeller_rps": float("nan")}, "propeller_rps"),
])
def test_bad_disturbance_inputs_are_refused_by_name(kwargs, field):
    with pytest.raises(ValueError, match=field):
        step_nd(initial_state(), 0.0, **kwargs)
    with pytest.raises(ValueError, match=field):
        step_nd(np.tile(initial_state(), (3, 1)), 0.0, **kwargs)
