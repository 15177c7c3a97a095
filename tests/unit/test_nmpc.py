"""The NMPC path follower core (kcs_nmpc): contour errors, limits, fallback, closed loop.

* contour error to the polyline: signed on a segment, radial at a vertex, the corner
  "unfolded" past a vertex, the arclength window;
* a straight line from a heading error: steady cross-track error below 1e-3 L, every command
  within the rudder angle and rate limits (also with tighter limits that bind);
* a forced solver failure takes the fallback (shifted plan, then PD-ILOS) and is counted;
* the compiled linearisation gives the numbers of the CasADi virtual machine, cached or not;
* on the paper's ellipse the NMPC finishes with finite decisions, no fallback, and a lower
  RMS error than PD-ILOS.
"""

import math

import casadi as ca
import numpy as np
import pytest

from kcs_guidance.controllers import Controller, PDILOSController
from kcs_guidance.paths import Scenario, load_scenario
from kcs_guidance.runner import run_closed_loop
from kcs_nmpc.codegen import compiled_function
from kcs_nmpc.contour import ContourPath
from kcs_nmpc.nmpc import NMPCConfig, NMPCController, linearisation_function, shift_plan
from kcs_sim.constants import RUDDER_LIMIT_RAD, RUDDER_RATE_MAX_ND
from kcs_sim.model import DELTA, Y, initial_state

DT = 0.3


# ------------------------------------------------------------------ contour error
def test_contour_error_is_signed_on_a_segment_and_radial_at_a_vertex():
    path = ContourPath(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), extension_L=5.0)
    pr = path.project(np.array([[4.0, 0.5], [4.0, -0.25], [-1.0, -1.0]]), -1.0, 30.0)
    assert pr.error_L == pytest.approx([0.5, -0.25, math.sqrt(2.0)])   # > 0 to starboard
    assert pr.s_L == pytest.approx([4.0, 4.0, 0.0])
    np.testing.assert_allclose(pr.normal[2], [-math.sqrt(0.5), -math.sqrt(0.5)])
    assert path.length_L == pytest.approx(20.0)


def test_contour_unfolds_the_corner_for_a_position_past_the_vertex():
    path = ContourPath(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), extension_L=5.0)
    pr = path.project(np.array([[12.0, 0.0]]), 0.0, 30.0)     # ran 2 L past the 90 deg corner
    np.testing.assert_allclose(pr.q_L[0], [10.0, 2.0])         # 2 L along the next leg
    assert pr.error_L[0] == pytest.approx(math.sqrt(8.0))
    assert pr.path_angle_rad[0] == pytest.approx(math.pi / 2)  # the next leg's heading


def test_contour_window_excludes_the_far_part_of_a_closed_path():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 0.5]])
    path = ContourPath(square, extension_L=5.0)
    p = np.array([[0.2, 0.3]])                   # near both the start and the end
    assert path.project(p, -1.0, 10.0).s_L[0] == pytest.approx(0.2)
    assert path.project(p, 25.0, 45.0).s_L[0] > 35.0


def test_shift_plan_advances_by_one_interval_and_repeats_the_last():
    np.testing.assert_array_equal(shift_plan(np.arange(5.0), 0.3, 0.3), [1, 2, 3, 4, 4])


# ------------------------------------------------------------------ closed loop
def _line(psi0_rad: float) -> Scenario:
    return Scenario(name="line", waypoints_L=np.array([[40.0, 0.0]]), start_psi_rad=psi0_rad)


def _assert_within_limits(res, limit_rad: float, rate_nd: float) -> None:
    cmd = res.rudder_cmd_rad
    assert np.isfinite(cmd).all()
    assert np.abs(cmd).max() <= limit_rad + 1e-12
    steps = np.abs(np.diff(np.concatenate(([res.states_nd[0, DELTA]], cmd))))
    assert steps.max() <= rate_nd * DT + 1e-12
    actual_rate = np.abs(np.diff(res.states_nd[:, DELTA])) / DT
    assert actual_rate.max() <= rate_nd + 1e-9


def test_straight_line_steady_error_below_1e_3_L_within_the_rudder_limits():
    ctrl = NMPCController()
    assert isinstance(ctrl, Controller)
    res = run_closed_loop(_line(0.3), ctrl)
    assert res.termination == "finished"
    steady = res.time_nd >= 25.0
    assert steady.sum() > 20
    assert np.abs(res.states_nd[steady, Y]).max() < 1e-3
    _assert_within_limits(res, RUDDER_LIMIT_RAD, RUDDER_RATE_MAX_ND)
    assert ctrl.stats.solve_failures == 0 and ctrl.stats.fallback_count == 0


def test_tighter_rudder_limits_bind_and_hold():
    limit, rate = math.radians(10.0), 0.3
    ctrl = NMPCController(rudder_limit_rad=limit, rudder_rate_limit_nd=rate)
    res = run_closed_loop(_line(-0.5), ctrl)
    assert res.termination == "finished"
    _assert_within_limits(res, limit, rate)
    assert np.abs(res.rudder_cmd_rad).max() == pytest.approx(limit)   # the limit was active
    steps = np.abs(np.diff(res.rudder_cmd_rad))
    assert steps.max() == pytest.approx(rate * DT)


def test_forced_failure_takes_the_shifted_plan_then_pd_ilos_and_is_counted():
    cfg = NMPCConfig()
    ctrl = NMPCController(cfg)
    sc = load_scenario("ellipse_calm")
    state = initial_state(u_nd=1.0, x_L=sc.start_x_L, y_L=sc.start_y_L, psi_rad=sc.start_psi_rad)
    ctrl.reset(sc.waypoints_L, state)
    ctrl.act(state, DT)
    planned = ctrl._plan.copy()                      # the warm start of the next decision
    ctrl.force_failures(2)
    assert ctrl.act(state, DT) == planned[0]
    assert ctrl.act(state, DT) == planned[1]
    assert "forced failure" in ctrl.last_reason
    st = ctrl.stats
    assert (st.solve_failures, st.fallback_count, st.fallback_sources["shifted_plan"]) == (2, 2, 2)
    ctrl.force_failures(cfg.horizon_steps)           # outlasts the plan: PD-ILOS takes over
    cmds = [ctrl.act(state, DT) for _ in range(cfg.horizon_steps)]
    assert np.isfinite(cmds).all()
    assert st.fallback_sources["pd_ilos"] >= 1
    assert st.solve_failures == st.fallback_count == 2 + cfg.horizon_steps
    ctrl.act(state, DT)                              # and the solver is back
    assert st.solve_failures == 2 + cfg.horizon_steps and ctrl.last_reason == ""
    assert ctrl.report()["fallback_count"] == st.fallback_count


def test_a_failure_at_the_cold_start_falls_back_to_pd_ilos():
    ctrl = NMPCController()
    state = initial_state()
    ctrl.reset(np.array([[20.0, 5.0]]), state)
    pd = PDILOSController()
    pd.reset(np.array([[20.0, 5.0]]), state)
    ctrl.force_failures(1)
    cmd = ctrl.act(state, DT)
    assert ctrl.stats.fallback_sources == {"shifted_plan": 0, "pd_ilos": 1}
    rate = RUDDER_RATE_MAX_ND * DT
    assert cmd == pytest.approx(float(np.clip(pd.act(state, DT), -rate, rate)))


def test_compiled_function_is_cached_and_gives_the_same_numbers(tmp_path):
    x = ca.SX.sym("x", 3)
    fn = ca.Function("kcs_nmpc_probe", [x], [ca.sin(x) * ca.sqrt(1.0 + x * x)])
    fresh = compiled_function(fn, tmp_path)          # compiles into the empty cache
    assert len(list(tmp_path.glob("*.so"))) == 1
    cached = compiled_function(fn, tmp_path)         # loads it
    assert len(list(tmp_path.glob("*.so"))) == 1
    v = np.array([0.3, -1.7, 2.5])
    for f in (fresh, cached):
        np.testing.assert_array_equal(np.asarray(f(v)), np.asarray(fn(v)))


def test_compiled_linearisation_equals_the_virtual_machine():
    compiled = linearisation_function(NMPCConfig())
    vm = linearisation_function(NMPCConfig(compiled=False))
    x0 = np.array([0.9, 0.05, -0.02, 1.0, 2.0, 0.3, 0.1])
    u = np.linspace(-0.4, 0.5, NMPCConfig().horizon_steps)
    for a, b in zip(compiled(x0, u, 1.6), vm(x0, u, 1.6)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)


def test_ellipse_finishes_with_finite_decisions_and_beats_pd_ilos():
    ctrl = NMPCController()
    res = run_closed_loop("ellipse_calm", ctrl)
    pd = run_closed_loop("ellipse_calm", PDILOSController())
    assert res.termination == "finished"
    assert np.isfinite(res.rudder_cmd_rad).all()
    assert ctrl.stats.fallback_count == 0 and ctrl.stats.decisions == len(res.rudder_cmd_rad) + 1
    assert res.metrics["rms_cte_L"] < 0.75 * pd.metrics["rms_cte_L"]
    assert res.metrics["mean_abs_rudder_deg"] < 1.25 * pd.metrics["mean_abs_rudder_deg"]


def test_a_per_position_window_keeps_a_point_off_a_later_leg_that_passes_near():
    """A hairpin: the return leg runs 0.4 L beside the outbound one. A point beside the
    outbound leg is nearest to the return leg over the whole path, but its own window (what
    the prediction can have sailed) ends before the turn, so it is referred to the first leg."""
    from kcs_nmpc.contour import ContourPath

    path = ContourPath(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 0.4], [0.0, 0.4]]), 5.0)
    p = np.array([[5.0, 0.3]])
    whole = path.project(p, 0.0, path.length_L)
    assert whole.s_L[0] > 10.4 and abs(whole.error_L[0]) == pytest.approx(0.1)
    own = path.project(p, 0.0, np.array([6.0]))
    assert own.s_L[0] == pytest.approx(5.0) and abs(own.error_L[0]) == pytest.approx(0.3)


def _sea_line(name: str) -> Scenario:
    """A straight 40 L line north in the named sea state, from on the line."""
    from kcs_sim.sea import sea_state
    return Scenario(name="line_sea", waypoints_L=np.array([[40.0, 0.0]]), sea=sea_state(name))


@pytest.mark.slow
def test_the_estimator_finds_a_uniform_current_and_the_slow_propeller_and_the_calm_is_calm():
    from kcs_sim.constants import U_DES_MPS
    cur = run_closed_loop(_sea_line("calm_c10"), est := NMPCController())   # 1 m/s to west
    np.testing.assert_allclose(est.disturbance.drift_nd, [0.0, -1.0 / U_DES_MPS], atol=2e-3)
    off = run_closed_loop(_sea_line("calm_c10"), NMPCController(estimate_disturbance=False))
    late = cur.time_nd >= 25.0
    assert np.abs(cur.states_nd[late, Y]).mean() < 0.5 * np.abs(off.states_nd[late, Y]).mean()
    run_closed_loop(_sea_line("calm_slow"), slow := NMPCController())         # 0.8 rev/s
    assert slow.disturbance.propeller_rps == pytest.approx(0.8, rel=0.02)
    run_closed_loop(_line(0.3), calm := NMPCController())
    assert np.all(calm.disturbance.drift_nd == 0.0) and calm.disturbance.updates > 50
    assert calm.disturbance.propeller_rps == NMPCController().disturbance.propeller_rps
