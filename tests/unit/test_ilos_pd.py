"""ILOS guidance and the PD heading autopilot, alone and in closed loop with the KCS model."""

import math

import numpy as np
import pytest

from kcs_guidance.controllers import ILOSGuidance, PDILOSConfig, PDILOSController
from kcs_guidance.ilos import ILOS
from kcs_guidance.pd import PDHeadingController, command_at_limit
from kcs_sim.constants import RUDDER_LIMIT_RAD, U_DES_MPS
from kcs_sim.model import DELTA, PSI, R, Y, initial_state, step_nd, wind_from_to_rad

DT = 0.3


# ------------------------------------------------------------------ ILOS alone
def test_ilos_law_values():
    g = ILOS(lookahead_L=2.0, kappa=0.05)
    assert g.kp == pytest.approx(0.5) and g.ki == pytest.approx(0.025)
    assert g.desired_heading_rad(0.3, 0.0) == pytest.approx(0.3)
    # ship 1 L to starboard of a northbound path: steer to port by atan(y_e / Delta)
    assert g.desired_heading_rad(0.0, 1.0) == pytest.approx(-math.atan(0.5))
    g.reset(4.0)
    assert g.desired_heading_rad(0.0, 1.0) == pytest.approx(-math.atan(0.5 + 0.025 * 4.0))


def test_ilos_integrator_is_fossens_rate_with_euler():
    g = ILOS(lookahead_L=2.0, kappa=0.05)
    g.reset(1.0)
    g.integrate(1.5, 0.3)
    rate = 2.0 * 1.5 / (4.0 + (1.5 + 0.05 * 1.0) ** 2)
    assert g.y_int_L == pytest.approx(1.0 + 0.3 * rate)
    g.reset()
    assert g.y_int_L == 0.0


def test_ilos_anti_windup_clamps_the_integral_angle():
    g = ILOS(lookahead_L=2.0, kappa=0.05, max_integral_angle_rad=math.radians(30.0))
    for _ in range(20000):
        g.integrate(-1.0, 0.3)
    assert g.ki * g.y_int_L == pytest.approx(-math.tan(math.radians(30.0)))
    g.integrate(+1.0, 0.3)                  # leaves the limit at once when the error reverses
    assert g.ki * g.y_int_L > -math.tan(math.radians(30.0))


def test_ilos_without_integral_gain_has_no_integral():
    g = ILOS(kappa=0.0)
    g.integrate(3.0, 10.0)
    assert g.y_int_L == 0.0


def test_ilos_desired_heading_is_wrapped():
    g = ILOS()
    psi_d = g.desired_heading_rad(math.pi, -1.0)         # southbound path, ship to port
    assert -math.pi <= psi_d < math.pi
    assert psi_d == pytest.approx(math.atan(0.5) - math.pi)


def test_ilos_refuses_bad_parameters():
    with pytest.raises(ValueError):
        ILOS(lookahead_L=0.0)
    with pytest.raises(ValueError):
        ILOS(kappa=-0.1)
    with pytest.raises(ValueError):
        PDILOSConfig(control_period_nd=0.0)


# ------------------------------------------------------------------ PD alone
def test_pd_law_signs_and_gains():
    pd = PDHeadingController()
    assert pd.command(0.1, 0.0, 0.0) == pytest.approx(2.5 * 0.1)        # turn to starboard
    assert pd.command(0.0, 0.0, 0.02) == pytest.approx(-4.0 * 0.02)     # damp the yaw rate
    assert not pd.saturated


def test_pd_saturates_at_35_degrees():
    pd = PDHeadingController()
    assert pd.command(1.0, 0.0, 0.0) == pytest.approx(RUDDER_LIMIT_RAD)
    assert pd.saturated
    assert pd.command(-1.0, 0.0, 0.0) == pytest.approx(-RUDDER_LIMIT_RAD)
    assert RUDDER_LIMIT_RAD == pytest.approx(math.radians(35.0))


def test_pd_heading_error_wraps_across_pi():
    pd = PDHeadingController()
    d = pd.command(math.radians(179.0), math.radians(-179.0), 0.0)
    assert pd.heading_error_rad == pytest.approx(math.radians(-2.0))
    assert d == pytest.approx(2.5 * math.radians(-2.0))
    # the model integrates psi without wrapping: 2 turns plus 0.1 rad is 0.1 rad
    assert pd.command(0.0, 4.0 * math.pi + 0.1, 0.0) == pytest.approx(-0.25)


# ------------------------------------------------------------------ closed loop
def _line_run(kappa, wind_mps=0.0, wind_from_deg=0.0, y0_L=3.0, heading_rad=0.0,
              direction=1.0, time_nd=200.0):
    """Ship at lateral offset y0 from a straight path through the origin (north or south)."""
    ctrl = PDILOSController(kappa=kappa)
    s = initial_state(y_L=y0_L, psi_rad=heading_rad)
    ctrl.reset(np.array([[direction * 400.0, 0.0]]), s, start_xy_L=(0.0, 0.0))
    n = int(round(time_nd / DT))
    states = np.empty((n + 1, 7))
    states[0] = s
    vw, bw = wind_mps / U_DES_MPS, float(wind_from_to_rad(math.radians(wind_from_deg)))
    for k in range(n):
        s = step_nd(s, ctrl.act(s, DT), DT, vw, bw)
        states[k + 1] = s
    t = DT * np.arange(n + 1)
    return t, states, ctrl


def test_ilos_pd_brings_the_ship_onto_the_line_from_3L_in_calm_water():
    t, s, _ = _line_run(kappa=0.05)
    y = s[:, Y]
    assert y[0] == 3.0
    assert abs(y[t <= 30.0][-1]) < 0.1                  # most of the way within 30 L of run
    assert np.max(np.abs(y[t >= 60.0])) < 0.03
    assert np.max(np.abs(y[t >= 150.0])) < 0.005
    assert np.max(np.abs(s[t >= 150.0, DELTA])) < math.radians(0.5)


def test_integral_removes_the_steady_offset_of_a_beam_wind():
    # 20 m/s from the east, the ship runs north: pushed west (negative y)
    t, s_i, ctrl = _line_run(kappa=0.05, wind_mps=20.0, wind_from_deg=90.0)
    _, s_p, _ = _line_run(kappa=0.0, wind_mps=20.0, wind_from_deg=90.0)
    late = t >= 150.0
    offset_p = s_p[late, Y]
    offset_i = s_i[late, Y]
    # without the integral: a steady downwind offset remains
    assert np.mean(offset_p) < -0.02
    assert np.ptp(offset_p) < 0.002
    # with it: the offset goes to (near) zero, the integral holds the crab angle
    assert np.max(np.abs(offset_i)) < 0.1 * abs(np.mean(offset_p))
    assert ctrl.ilos.y_int_L < 0.0
    # steady rudder is the same (it balances the wind moment either way)
    assert s_i[-1, DELTA] == pytest.approx(s_p[-1, DELTA], abs=math.radians(0.05))


def test_southbound_line_heading_crosses_pi_without_spinning():
    # path due south (pi_p = pi), ship 3 L to its port side (east) heading south
    t, s, _ = _line_run(kappa=0.05, y0_L=3.0, heading_rad=math.pi, direction=-1.0)
    late = t >= 100.0
    assert np.max(np.abs(s[late, Y])) < 0.02
    assert np.all(np.cos(s[late, PSI]) < -0.999)        # heading stays near +-pi
    assert np.max(np.abs(s[:, R])) < 0.5                # no full-rudder spin
    assert np.ptp(s[:, PSI]) < math.pi / 2              # never more than a quarter turn


def test_conditional_integration_freezes_the_integral_after_a_saturated_command():
    ctrl = PDILOSController()
    s = initial_state(y_L=3.0, psi_rad=math.pi)        # pointing the wrong way: full rudder
    ctrl.reset(np.array([[400.0, 0.0]]), s, start_xy_L=(0.0, 0.0))
    d = ctrl.act(s, DT)                                # previous command: none, integrates
    assert abs(d) == pytest.approx(RUDDER_LIMIT_RAD) and ctrl.pd.saturated
    assert ctrl.status.integrated
    y1 = ctrl.ilos.y_int_L
    assert y1 > 0.0
    ctrl.act(s, DT)                                    # previous command saturated: frozen
    assert not ctrl.status.integrated
    assert ctrl.ilos.y_int_L == y1
    s2 = initial_state(y_L=0.3)                        # small error: no saturation
    ctrl.reset(np.array([[400.0, 0.0]]), s2, start_xy_L=(0.0, 0.0))
    ctrl.act(s2, DT)
    assert not ctrl.pd.saturated
    ctrl.act(s2, DT)
    assert ctrl.status.integrated and ctrl.ilos.y_int_L > 0.0
    assert ctrl.status.errors.cross_track_error_L == pytest.approx(0.3)


def test_anti_windup_reads_the_applied_command_when_the_caller_gives_it():
    """A late answer: the ship got another command than the controller's latest; the
    integral follows the command applied (as the ILOS node reads ShipState), both ways."""
    lim = RUDDER_LIMIT_RAD
    s = initial_state(y_L=3.0, psi_rad=math.pi)        # own answers saturated
    ctrl = PDILOSController()
    ctrl.reset(np.array([[400.0, 0.0]]), s, start_xy_L=(0.0, 0.0))
    ctrl.act(s, DT)
    assert ctrl.pd.saturated
    ctrl.act(s, DT, applied_command_rad=0.5 * lim)     # applied: an older, smaller answer
    assert ctrl.status.integrated
    s2 = initial_state(y_L=0.3)                        # own answers not saturated
    ctrl.reset(np.array([[400.0, 0.0]]), s2, start_xy_L=(0.0, 0.0))
    ctrl.act(s2, DT)
    assert not ctrl.pd.saturated
    y1 = ctrl.ilos.y_int_L
    ctrl.act(s2, DT, applied_command_rad=-lim)         # applied: a saturated one
    assert not ctrl.status.integrated and ctrl.ilos.y_int_L == y1
    assert command_at_limit(lim - 1e-13, lim) and not command_at_limit(lim - 1e-9, lim)


def test_ilos_guidance_reports_the_course_error_of_the_state():
    g = ILOSGuidance()
    g.reset(np.array([[0.0, 20.0]]), (0.0, 0.0))      # eastbound path
    s = initial_state(psi_rad=math.radians(80.0))
    s[1] = 0.1                                         # sway to starboard: course > heading
    out = g.update(s, DT)
    chi = math.radians(80.0) + math.atan2(0.1, 1.0)
    assert out.errors.course_error_rad == pytest.approx(chi - math.pi / 2)
    assert out.desired_heading_rad == pytest.approx(math.pi / 2)
    assert not g.finished
