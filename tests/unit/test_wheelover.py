"""Wheel-over switching: d_wo = R tan(theta/2) + lag (kcs_guidance.wheelover), the rule in the
waypoint manager, the default rule left as it was, and the pd_wheelover controller."""

import dataclasses
import math

import numpy as np
import pytest

from kcs_guidance.controllers import PDILOSConfig, PDILOSController
from kcs_guidance.waypoints import WaypointManager
from kcs_guidance.wheelover import (MAX_LEG_FRACTION, steady_turn_radius_L,
                                    switch_distances_L, wheel_over_distance_L)
from kcs_sim.maneuvers import turning_circle
from kcs_sim.model import X, Y

NORTH_THEN_EAST = np.array([[10.0, 0.0], [10.0, 10.0]])   # start (0, 0): 90 deg to starboard
NORTH_THEN_WEST = np.array([[10.0, 0.0], [10.0, -10.0]])  # 90 deg to port


@pytest.mark.parametrize("theta_deg, radius_L, lag_L, expected_L", [
    (90.0, 1.5, 0.0, 1.5),
    (120.0, 1.5, 0.0, 2.598076),        # 1.5 tan(60 deg) = 1.5 sqrt(3)
    (-120.0, 1.5, 0.0, 2.598076),       # a port turn: the same distance
    (0.0, 1.5, 0.3, 0.3),               # no corner: the lag allowance alone
    (60.0, 2.0, 0.25, 2.0 / math.sqrt(3.0) + 0.25),
])
def test_wheel_over_distance_hand_values(theta_deg, radius_L, lag_L, expected_L):
    got = wheel_over_distance_L(math.radians(theta_deg), radius_L, lag_L)
    assert got == pytest.approx(expected_L, abs=1e-6)


@pytest.mark.parametrize("args, field", [((math.radians(200), 1.5, 0.0), "turn_rad"),
                                         ((0.5, 0.0, 0.0), "radius_L"),
                                         ((0.5, 1.5, -0.1), "lag_L"),
                                         ((math.nan, 1.5, 0.0), "turn_rad")])
def test_wheel_over_distance_refuses_bad_input_naming_it(args, field):
    with pytest.raises(ValueError, match=field):
        wheel_over_distance_L(*args)


def test_steady_turn_radius_is_the_radius_of_the_simulated_circle():
    """R = U / |r| of the steady turn equals half the width of the track's last full circle
    (calm: the circle does not drift), to each side; the port turn is the tighter here."""
    for side in ("starboard", "port"):
        r_L = steady_turn_radius_L(35.0, side)
        s = turning_circle(side, 35.0, heading_change_end_deg=720.0).states
        turned = np.abs(s[:, 5] - s[0, 5])
        last = s[turned >= turned[-1] - 2.0 * math.pi]
        assert 0.5 * np.ptp(last[:, X]) == pytest.approx(r_L, rel=2e-3)
        assert 0.5 * np.ptp(last[:, Y]) == pytest.approx(r_L, rel=2e-3)
    assert steady_turn_radius_L(35.0, "port") < steady_turn_radius_L(35.0, "starboard")
    assert steady_turn_radius_L(20.0) > steady_turn_radius_L(35.0)     # less rudder, wider
    with pytest.raises(ValueError, match="wheel_over_rudder_deg"):
        steady_turn_radius_L(40.0)


def _wheel_over(wp, lag_L=0.0, rudder_deg=35.0):
    wm = WaypointManager(switching_rule="wheel_over", wheel_over_rudder_deg=rudder_deg,
                         wheel_over_lag_L=lag_L)
    wm.reset(wp, (0.0, 0.0))
    return wm


def _switch_x(wm, y_L=0.0):
    """First x (north, 1e-3 L steps from 6 L) at which the manager leaves the first leg."""
    for x in np.arange(6.0, 10.5, 1e-3):
        if wm.update(float(x), y_L).switched:
            return float(x)
    raise AssertionError("no switch")


@pytest.mark.parametrize("wp, side", [(NORTH_THEN_EAST, "starboard"),
                                      (NORTH_THEN_WEST, "port")])
def test_switch_happens_at_the_wheel_over_distance_of_a_corner(wp, side):
    lag = 0.25
    d_wo = steady_turn_radius_L(35.0, side) * math.tan(math.radians(45.0)) + lag
    wm = _wheel_over(wp, lag_L=lag)
    assert wm.wheel_over_distances_L[0] == pytest.approx(d_wo)
    assert _switch_x(wm) == pytest.approx(10.0 - d_wo, abs=2e-3)
    # along-track: 3 L off the leg, far outside any circle, the switch comes at the same x
    assert _switch_x(_wheel_over(wp, lag_L=lag), y_L=-3.0) == pytest.approx(10.0 - d_wo,
                                                                           abs=2e-3)


def test_the_default_rule_is_the_circle_of_acceptance_unchanged():
    default = WaypointManager()
    default.reset(NORTH_THEN_EAST, (0.0, 0.0))
    explicit = WaypointManager(2.0, 0.5, "acceptance")
    explicit.reset(NORTH_THEN_EAST, (0.0, 0.0))
    assert default.switching_rule == PDILOSConfig().switching_rule == "acceptance"
    assert np.all(default.wheel_over_distances_L == 0.0)
    assert _switch_x(default) == pytest.approx(8.0, abs=2e-3)        # the 2 L circle
    assert _switch_x(explicit, y_L=-3.0) == pytest.approx(10.0, abs=2e-3)  # the normal
    # the wheel-over rule does not use the circle: off the leg it switches before the normal
    assert _switch_x(_wheel_over(NORTH_THEN_EAST), y_L=-3.0) < 9.0


def test_the_last_waypoint_keeps_its_circle_and_a_short_leg_caps_the_distance():
    wp = np.array([[3.0, 0.0], [3.0 - 8.0 * math.cos(math.radians(30)),
                                8.0 * math.sin(math.radians(30))]])     # 150 deg after 3 L
    wm = _wheel_over(wp)
    assert wm.wheel_over_distances_L[0] == pytest.approx(MAX_LEG_FRACTION * 3.0)
    assert wm.wheel_over_distances_L[-1] == 0.0
    e = None
    for x in np.arange(0.0, 3.0, 0.01):
        e = wm.update(float(x), 0.0)
        if e.switched:
            break
    assert e.switched and x == pytest.approx(3.0 * (1.0 - MAX_LEG_FRACTION), abs=0.011)
    end = wp[-1]
    assert not wm.update(end[0] + 0.6, end[1]).finished          # 0.6 L out: not yet
    assert wm.update(end[0] + 0.45, end[1]).finished             # inside the 0.5 L circle


def test_switch_distances_use_each_corner_side():
    angles = np.radians([0.0, 90.0, -30.0, 0.0])     # starboard 90, port 120, starboard 30
    got = switch_distances_L(angles, [20.0] * 4, 35.0, 0.0)
    r_s, r_p = steady_turn_radius_L(35.0, "starboard"), steady_turn_radius_L(35.0, "port")
    assert got == pytest.approx([r_s, r_p * math.tan(math.radians(60.0)),
                                 r_s * math.tan(math.radians(15.0)), 0.0])


@pytest.mark.parametrize("kwargs, field", [({"switching_rule": "arc"}, "switching_rule"),
                                           ({"wheel_over_rudder_deg": 40.0},
                                            "wheel_over_rudder_deg"),
                                           ({"wheel_over_lag_L": -1.0}, "wheel_over_lag_L")])
def test_bad_rule_settings_are_refused_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        WaypointManager(**kwargs)
    with pytest.raises(ValueError, match=field):
        PDILOSConfig(**kwargs)


def test_pd_wheelover_is_an_evaluate_controller_and_turns_earlier():
    """make_factories' pd_wheelover runs the wheel-over rule; on a 120 deg corner (d_wo at
    35 deg about 2.6 L) PD-ILOS with that rule leaves the first leg before the 2 L circle."""
    from training.evaluate import make_factories
    ctrl = make_factories(None, None, ["pd_wheelover"])["pd_wheelover"]()
    assert ctrl.name == "pd_wheelover" and ctrl.config.switching_rule == "wheel_over"
    wp = np.array([[12.0, 0.0], [12.0 - 10.0 * math.cos(math.radians(60)),
                                 10.0 * math.sin(math.radians(60))]])
    state = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    switch_x = {}
    for name, cfg in (("acceptance", PDILOSConfig()),
                      ("wheel_over", dataclasses.replace(PDILOSConfig(),
                                                         switching_rule="wheel_over"))):
        c = PDILOSController(cfg)
        c.reset(wp, state)
        for x in np.arange(0.0, 12.0, 0.01):
            c.act(np.array([1.0, 0.0, 0.0, x, 0.0, 0.0, 0.0]), 0.3)
            if c.waypoints.active_index == 1:
                switch_x[name] = x
                break
    assert switch_x["acceptance"] == pytest.approx(10.0, abs=0.011)
    assert switch_x["wheel_over"] == pytest.approx(
        12.0 - steady_turn_radius_L(35.0, "starboard") * math.tan(math.radians(60.0)) - 0.2,
        abs=0.011)


def test_tune_pd_searches_the_wheel_over_settings_instead_of_the_circle():
    from training.evaluation.validation import random_paths
    from training.tune_pd import RANGES, ranges_of, search
    assert "switch_radius_L" not in ranges_of("wheel_over")
    assert {"wheel_over_rudder_deg", "wheel_over_lag_L"} <= set(ranges_of("wheel_over"))
    assert ranges_of("acceptance") is RANGES
    with pytest.raises(ValueError, match="switching-rule"):
        ranges_of("arc")
    paths = random_paths(5, 1, 3, 5.0, 8.0, 60.0)
    rows = search(paths, 3, 0, "wheel_over")
    assert [r["config"]["switching_rule"] for r in rows] == ["wheel_over"] * 3
    assert rows[0]["config"]["wheel_over_rudder_deg"] == PDILOSConfig().wheel_over_rudder_deg
    for r in rows[1:]:
        assert 10.0 <= r["wheel_over_rudder_deg"] <= 35.0 and 0.0 <= r["wheel_over_lag_L"] <= 1.5
