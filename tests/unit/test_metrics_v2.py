"""Benchmark protocol v2 metrics (docs/benchmark/protocol.md) on hand-made tracks: the feasible
pass distance, completion v2 against the 0.5 L rule, per-category means, geometric-mean ratio."""
import math

import numpy as np
import pytest

from kcs_guidance.metrics import (R_MIN_L, category_means, category_ratios, completion_v2,
                                  compute_metrics, feasible_pass_distance_L,
                                  geometric_mean_ratio, turn_angles_rad)


def _filleted_corner(start, vertex, end, radius_L, n=2001):
    """A track (N, 2) [L] along start -> vertex -> end with the corner replaced by the arc of
    ``radius_L`` tangent to both legs: the track of a ship turning on that radius."""
    a, v, b = (np.asarray(p, dtype=float) for p in (start, vertex, end))
    u_in = (v - a) / np.linalg.norm(v - a)
    u_out = (b - v) / np.linalg.norm(b - v)
    theta = math.acos(float(np.clip(u_in @ u_out, -1.0, 1.0)))
    t = radius_L * math.tan(0.5 * theta)                  # tangent point distance from v
    p_in, p_out = v - t * u_in, v + t * u_out
    side = np.sign(u_in[0] * u_out[1] - u_in[1] * u_out[0])
    normal = side * np.array([-u_in[1], u_in[0]])        # towards the centre
    centre = p_in + radius_L * normal
    a0 = math.atan2(*(p_in - centre)[::-1])
    a1 = a0 + side * theta
    ang = np.linspace(a0, a1, n)
    arc = centre + radius_L * np.column_stack((np.cos(ang), np.sin(ang)))
    leg_in = a + np.linspace(0.0, 1.0, n)[:, None] * (p_in - a)
    leg_out = p_out + np.linspace(0.0, 1.0, n)[:, None] * (b - p_out)
    return np.vstack((leg_in, arc, leg_out))


def _completed_v1(track, wp):
    t = np.arange(len(track), dtype=float)
    return compute_metrics(t, track[:, 0], track[:, 1], np.zeros(len(t)), wp,
                           start_xy_L=(0.0, 0.0))["completed"]


def test_pass_distance_hand_values():
    # 0.5 L + 1.5 L (1/cos(theta/2) - 1): the 0.62 L (90 deg) and 4.3 L (150 deg)
    got = feasible_pass_distance_L(np.radians([0.0, 90.0, 120.0, 150.0]))
    np.testing.assert_allclose(got, [0.5, 0.5 + 1.5 * (math.sqrt(2.0) - 1.0), 0.5 + 1.5,
                                     0.5 + 1.5 * (1.0 / math.cos(math.radians(75.0)) - 1.0)],
                               rtol=1e-12)
    assert got[3] == pytest.approx(4.7956, abs=1e-4)
    assert feasible_pass_distance_L(math.pi / 2, r_min_L=0.0) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="turn_rad"):
        feasible_pass_distance_L(-0.1)
    with pytest.raises(ValueError, match="r_min_L"):
        feasible_pass_distance_L(1.0, r_min_L=-1.0)


def test_turn_angles_of_a_polyline():
    # north 10 L, right 90 deg (east), then 120 deg to the left of east; last vertex 0
    v = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0],
                  [10.0 + 5.0 * math.cos(math.radians(-30.0)),
                   10.0 + 5.0 * math.sin(math.radians(-30.0))]])
    np.testing.assert_allclose(np.degrees(turn_angles_rad(v)), [90.0, 120.0, 0.0], atol=1e-9)
    assert turn_angles_rad(np.array([[0.0, 0.0], [3.0, 4.0]])).tolist() == [0.0]


@pytest.mark.parametrize("turn_deg", [90.0, 150.0])
def test_an_exact_arc_of_r_min_completes_under_v2_and_fails_the_half_L_rule(turn_deg):
    h = math.radians(turn_deg)
    vertex = np.array([10.0, 0.0])
    end = vertex + 10.0 * np.array([math.cos(h), math.sin(h)])
    wp = np.vstack((vertex, end))
    track = _filleted_corner((0.0, 0.0), vertex, end, R_MIN_L)
    closest = np.min(np.hypot(*(track - vertex).T))
    assert closest == pytest.approx(R_MIN_L * (1.0 / math.cos(h / 2) - 1.0), abs=1e-5)
    v2 = completion_v2(track, wp, (0.0, 0.0))
    assert v2["completed_v2"] and v2["waypoints_passed_v2"] == 2
    assert v2["pass_distance_L"][1] == 0.5                  # the end: no turn there
    assert not _completed_v1(track, wp)                      # 0.62 / 4.30 L > 0.5 L


def test_a_tighter_arc_passes_both_and_a_wider_one_fails_v2():
    vertex, end = np.array([10.0, 0.0]), np.array([10.0, 10.0])
    wp = np.vstack((vertex, end))
    tight = _filleted_corner((0.0, 0.0), vertex, end, 1.0)   # 0.41 L from the vertex
    assert completion_v2(tight, wp, (0.0, 0.0))["completed_v2"] and _completed_v1(tight, wp)
    wide = _filleted_corner((0.0, 0.0), vertex, end, 3.0)    # 1.24 L > 1.12 L
    out = completion_v2(wide, wp, (0.0, 0.0))
    assert not out["completed_v2"] and out["waypoints_passed_v2"] == 1


def test_a_track_that_stops_short_fails_both():
    wp = np.array([[10.0, 0.0], [10.0, 10.0]])
    track = np.vstack((np.column_stack((np.linspace(0, 10, 101), np.zeros(101))),
                       np.column_stack((np.full(86, 10.0), np.linspace(0, 8.5, 86)))))
    out = completion_v2(track, wp, (0.0, 0.0))
    assert out["waypoints_passed_v2"] == 1 and not out["completed_v2"]
    assert not _completed_v1(track, wp)


def test_category_means_per_category_in_order():
    rows = [{"rms": 1.0, "rud": 4.0, "done": True}, {"rms": 3.0, "rud": 6.0, "done": False},
            {"rms": 0.5, "rud": 2.0, "done": True}]
    got = category_means(rows, ["sharp", "sharp", "paper"], ("rms", "rud"), ("done",))
    assert list(got) == ["sharp", "paper"]
    assert got["sharp"] == {"rms": 2.0, "rud": 5.0, "done": 1, "n_paths": 2}
    assert got["paper"] == {"rms": 0.5, "rud": 2.0, "done": 1, "n_paths": 1}
    with pytest.raises(ValueError, match="categories"):
        category_means(rows, ["sharp"], ("rms",))


def test_geometric_mean_ratio_of_hand_values():
    ref = {"a": 0.4, "b": 0.4}
    assert geometric_mean_ratio({"a": 0.2, "b": 0.8}, ref) == pytest.approx(1.0)  # 0.5, 2
    assert geometric_mean_ratio({"a": 0.8, "b": 3.2}, ref) == pytest.approx(4.0)  # 2, 8
    three = {"a": 1.0, "b": 1.0, "c": 1.0}
    assert geometric_mean_ratio({"a": 0.5, "b": 0.25, "c": 1.0}, three) == \
        pytest.approx(0.125 ** (1 / 3))
    assert category_ratios({"a": 0.2, "b": 0.8, "extra": 9.0}, ref) == \
        pytest.approx({"a": 0.5, "b": 2.0})
    with pytest.raises(ValueError, match=r"\['b'\]"):
        geometric_mean_ratio({"a": 0.2}, ref)
    with pytest.raises(ValueError, match="category 'b'"):
        geometric_mean_ratio({"a": 0.2, "b": 0.0}, ref)


def test_r_min_is_the_models_steady_35_deg_turning_radius_rounded_up():
    from kcs_sim.maneuvers import turning_circle
    from kcs_sim.model import PSI, X, Y
    radii = []
    for side in ("starboard", "port"):
        s = turning_circle(side, 35.0, heading_change_end_deg=720.0).states
        last = s[np.abs(s[:, PSI]) >= np.abs(s[-1, PSI]) - 2.0 * math.pi]   # the last circle
        xy = last[:, [X, Y]]
        radii.append(float(np.mean(np.hypot(*(xy - xy.mean(axis=0)).T))))
    assert max(radii) <= R_MIN_L < max(radii) + 0.05
