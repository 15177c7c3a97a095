"""Physics and contract tests of the KCS MMG model core (kcs_sim.constants/angles/model)."""

import json
import math

import numpy as np
import pytest

from kcs_sim import bench
from kcs_sim import constants as c
from kcs_common.angles import sat, ssa
from kcs_sim.bench import turn_error_L
from kcs_sim.model import (DELTA, PSI, R, STATE_SIZE, U, V, X, Y, ModelDomainError,
                           derivative_nd, initial_state, state_from_si, state_to_si, step_nd,
                           wind_from_to_rad)

RUDDER_35 = math.radians(35.0)


def _same_to_4_significant(value: float, published: float) -> bool:
    """|value - published| within one unit of the published value's 4th significant digit."""
    unit = 10.0 ** (math.floor(math.log10(abs(published))) - 3)
    return abs(value - published) <= unit * (1.0 + 1e-9)


@pytest.mark.parametrize("value, published", [
    (c.M_ND, 0.18228), (c.MX_ND, 0.006269), (c.MY_ND, 0.155164), (c.JZZ_ND, 0.009268),
    (c.IZZ_ND, 0.011432), (c.XG_ND, -0.0148)])
def test_masses_equal_paper_table2(value, published):
    # J_zz' = 0.0092690 here; the paper prints 0.009268 (truncated): one unit of the 4th digit
    assert _same_to_4_significant(value, published)


def test_scales():
    assert c.U_DES_MPS == pytest.approx(12.35, abs=0.005)
    assert c.TIME_SCALE_S == pytest.approx(18.63, abs=0.01)
    assert c.RUDDER_RATE_MAX_ND == pytest.approx(math.radians(5.0) * c.L_M / c.U_DES_MPS)


def test_straight_running_holds_design_speed():
    s = initial_state()
    us = []
    for k in range(200):                       # t' = 60
        s = step_nd(s, 0.0)
        if k >= 99:                            # t' >= 30
            us.append(s[U])
    assert np.all(np.abs(np.array(us) - 1.0) < 0.01)
    assert s[V] == 0.0 and s[R] == 0.0 and s[PSI] == 0.0 and s[Y] == 0.0
    assert s[X] == pytest.approx(60.0, rel=0.01)
    # the propeller revolutions are the self-propulsion point: surge balance at u' = 1
    assert abs(derivative_nd(initial_state(), 0.0)[U]) < 1e-4


def test_positive_rudder_turns_to_starboard():
    s = initial_state()
    psi = [s[PSI]]
    for _ in range(40):                         # t' = 12
        s = step_nd(s, math.radians(20.0))
        psi.append(s[PSI])
    assert s[R] > 0.0
    assert np.all(np.diff(psi)[3:] > 0.0)       # heading increases (clockwise, NED)
    assert s[Y] > 0.0                           # heading north, the ship goes east
    s = initial_state()
    for _ in range(40):
        s = step_nd(s, -math.radians(20.0))
    assert s[R] < 0.0 and s[PSI] < 0.0 and s[Y] < 0.0


def test_rudder_actuator_rate_limit_and_saturation():
    s = initial_state()
    dt = 0.05
    s1 = step_nd(s, math.radians(90.0), dt_nd=dt, substeps=1)   # command saturates at 35 deg
    assert s1[DELTA] == pytest.approx(c.RUDDER_RATE_MAX_ND * dt, rel=1e-9)
    for _ in range(100):
        s1 = step_nd(s1, math.radians(90.0))
    assert s1[DELTA] == pytest.approx(RUDDER_35, abs=1e-9)


def test_batched_equals_single():
    rng = np.random.default_rng(3)
    n = 9
    states = np.tile(initial_state(), (n, 1))
    states[:, U] = rng.uniform(0.6, 1.0, n)
    delta_c = np.linspace(-RUDDER_35, RUDDER_35, n)
    wind = rng.uniform(0.0, 1.5, n)
    wind[0] = 0.0
    wind_to = rng.uniform(-math.pi, math.pi, n)
    singles = [states[i].copy() for i in range(n)]
    batch = states.copy()
    for _ in range(30):
        batch = step_nd(batch, delta_c, wind_speed_nd=wind, wind_to_rad=wind_to)
        singles = [step_nd(singles[i], float(delta_c[i]), wind_speed_nd=float(wind[i]),
                           wind_to_rad=float(wind_to[i])) for i in range(n)]
    assert np.max(np.abs(batch - np.array(singles))) <= 1e-12
    assert np.array_equal(batch, np.array(singles))     # same compiled routine: bitwise
    # scalar command broadcast over the batch
    b2 = step_nd(states, 0.1)
    assert np.array_equal(b2[4], step_nd(states[4].copy(), 0.1))


def test_step_returns_new_array_and_keeps_input():
    s = initial_state()
    before = s.copy()
    s1 = step_nd(s, 0.2)
    assert s1 is not s and s1.shape == (STATE_SIZE,)
    assert np.array_equal(s, before)
    batch = np.tile(s, (3, 1))
    assert step_nd(batch, np.array([0.1, 0.0, -0.1])).shape == (3, STATE_SIZE)
    with pytest.raises(ValueError, match="delta_c_rad"):
        step_nd(batch, np.zeros(2))
    with pytest.raises(ValueError, match="scalar"):
        step_nd(s, np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        step_nd(np.zeros(5), 0.0)


def test_rk4_agrees_with_tight_solve_ivp_on_35_deg_turn():
    # dt 0.3 nd, 3 RK4 sub-steps vs solve_ivp (DOP853, rtol 1e-10) at t' = 60
    assert turn_error_L() <= 1e-3


@pytest.mark.parametrize("u", [0.0, -0.3, 0.05])
def test_domain_error_on_non_positive_surge(u):
    s = initial_state(u_nd=u)
    with pytest.raises(ModelDomainError, match=r"ship 0: u_nd"):
        step_nd(s, 0.0)
    with pytest.raises(ModelDomainError, match="u_nd"):
        derivative_nd(s, 0.0)


def test_domain_error_on_nan_state_names_ship_and_quantity():
    batch = np.tile(initial_state(), (4, 1))
    batch[2, R] = np.nan
    with pytest.raises(ModelDomainError, match=r"ship 2: state r_nd"):
        step_nd(batch, 0.0)
    s = initial_state()
    s[PSI] = np.inf
    with pytest.raises(ModelDomainError, match="psi_rad"):
        step_nd(s, 0.0)


def test_nan_command_or_bad_wind_is_value_error():
    s = initial_state()
    with pytest.raises(ValueError, match="delta_c_rad") as err:
        step_nd(s, float("nan"))
    assert not isinstance(err.value, ModelDomainError)
    with pytest.raises(ValueError, match="wind_speed_nd"):
        step_nd(s, 0.0, wind_speed_nd=-0.1)
    with pytest.raises(ValueError, match="wind_to_rad"):
        step_nd(s, 0.0, wind_speed_nd=0.5, wind_to_rad=float("nan"))


def test_leaving_the_domain_during_a_step_raises():
    # a gale from dead ahead (V_w = 30 U_des) stops the ship within one step
    s = initial_state(u_nd=0.1)
    with pytest.raises(ModelDomainError, match="ship 0: the step"):
        for _ in range(50):
            s = step_nd(s, 0.0, wind_speed_nd=30.0, wind_to_rad=math.pi)


def test_step_size_validation():
    s = initial_state()
    with pytest.raises(ValueError, match="MAX_SUBSTEP_ND"):
        step_nd(s, 0.0, dt_nd=0.3, substeps=1)
    with pytest.raises(ValueError, match="substeps"):
        step_nd(s, 0.0, substeps=0)
    with pytest.raises(ValueError, match="dt_nd"):
        step_nd(s, 0.0, dt_nd=-0.1)


def test_wind_forces_act_in_the_right_directions():
    s = initial_state()
    calm = derivative_nd(s, 0.0)
    beam = derivative_nd(s, 0.0, wind_speed_nd=1.0, wind_to_rad=math.pi / 2)   # air moves east
    head = derivative_nd(s, 0.0, wind_speed_nd=1.0, wind_to_rad=math.pi)       # from ahead
    follow = derivative_nd(s, 0.0, wind_speed_nd=2.0, wind_to_rad=0.0)         # from astern
    assert beam[V] > calm[V] and beam[R] > calm[R]       # pushed to starboard
    assert head[U] < calm[U] < follow[U]
    # wind_speed_nd = 0 is calm air: no wind force, whatever the direction
    assert np.array_equal(calm, derivative_nd(s, 0.0, wind_speed_nd=0.0, wind_to_rad=1.0))


def test_wind_from_to_and_si_conversions():
    assert wind_from_to_rad(0.0) == pytest.approx(-math.pi)
    assert wind_from_to_rad(math.pi / 2) == pytest.approx(-math.pi / 2)
    assert np.allclose(wind_from_to_rad(np.array([0.1, -2.0])), [0.1 - math.pi, -2.0 + math.pi])
    s = np.array([1.0, -0.1, 0.3, 2.0, -1.0, 0.5, 0.2])
    si = state_to_si(s)
    assert si[0] == pytest.approx(c.U_DES_MPS)
    assert si[2] == pytest.approx(0.3 / c.TIME_SCALE_S)
    assert si[3] == pytest.approx(2.0 * c.L_M)
    assert si[5] == 0.5 and si[6] == 0.2
    assert np.allclose(state_from_si(si), s, rtol=1e-15)
    assert state_to_si(np.tile(s, (2, 1))).shape == (2, 7)


def test_ssa_and_sat():
    assert ssa(math.pi) == pytest.approx(-math.pi)
    assert ssa(3 * math.pi) == pytest.approx(-math.pi)
    assert ssa(-1e-17) < math.pi
    assert ssa(0.5) == 0.5
    a = ssa(np.array([7.0, -7.0, math.pi]))
    assert np.all((a >= -math.pi) & (a < math.pi))
    assert np.allclose(np.cos(a), np.cos([7.0, -7.0, math.pi]))
    assert sat(2.0, 1.0) == 1.0 and sat(-2.0, 1.0) == -1.0 and sat(0.3, 1.0) == 0.3
    assert np.array_equal(sat(np.array([-3.0, 0.0, 3.0]), 2.0), [-2.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="limit"):
        sat(1.0, -1.0)


@pytest.mark.slow
def test_bench_cli_json(capsys):
    assert bench.main(["--json", "--budget-s", "0.05"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"baseline_steps_per_s", "single", "batched", "turn_error_L", "threads",
                        "disturbed"}
    assert set(out["disturbed"]["batched"]) == {"64", "256", "1024"}
    assert out["disturbed"]["single"]["vs_calm"] > 0.0
    assert set(out["single"]) == {"steps_per_s", "ratio"}
    assert set(out["batched"]) == {"64", "256", "1024"}
    assert all(set(v) == {"ship_steps_per_s", "ratio"} for v in out["batched"].values())
    # Speed is reported by the benchmark, never asserted (a loaded machine would flake).
    assert all(v["ratio"] > 0.0 for v in out["batched"].values())
    assert out["turn_error_L"] <= 1e-3


def test_multicore_batch_equals_the_one_core_path():
    """Batches of PARALLEL_MIN_SHIPS or more run on all cores: bitwise the serial result, and a
    bad ship is still named."""
    from kcs_sim.model import PARALLEL_MIN_SHIPS

    n = PARALLEL_MIN_SHIPS + 37
    rng = np.random.default_rng(11)
    states = np.tile(initial_state(), (n, 1))
    states[:, U] = rng.uniform(0.6, 1.0, n)
    delta_c = rng.uniform(-RUDDER_35, RUDDER_35, n)
    wind = rng.uniform(0.0, 1.5, n)
    big = step_nd(states, delta_c, wind_speed_nd=wind, wind_to_rad=0.7)
    # The same ships in one-core batches below the threshold.
    parts = [step_nd(states[i:i + 50], delta_c[i:i + 50], wind_speed_nd=wind[i:i + 50],
                     wind_to_rad=0.7) for i in range(0, n, 50)]
    assert np.array_equal(big, np.vstack(parts))
    states[150, V] = np.nan
    with pytest.raises(ModelDomainError, match=r"ship 150: state v_nd"):
        step_nd(states, delta_c)
