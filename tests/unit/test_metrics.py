"""Metrics on hand-built trajectories with known values (kcs_guidance.metrics)."""

import math

import numpy as np
import pytest

from kcs_guidance import metrics as mod
from kcs_guidance.metrics import compute_metrics, path_cross_track_error_L, waypoints_reached
from kcs_sim.constants import L_M


def test_straight_line_offset_by_one_length_gives_rms_one():
    t = np.linspace(0.0, 100.0, 201)
    x = np.linspace(0.0, 20.0, 201)
    y = np.full_like(x, 1.0)
    m = compute_metrics(t, x, y, np.zeros_like(t), np.array([[20.0, 0.0]]), start_xy_L=(0, 0))
    assert m["rms_cte_L"] == pytest.approx(1.0)
    assert m["max_cte_L"] == pytest.approx(1.0)
    assert m["rms_cte_m"] == pytest.approx(L_M)
    assert m["max_cte_m"] == pytest.approx(L_M)
    assert m["time_s"] == pytest.approx(100.0)
    # 1 L off: outside the 0.5 L reach tolerance, so the waypoint does not count
    assert m["waypoints_reached"] == 0 and not m["completed"]
    assert math.isnan(m["time_to_last_waypoint_s"])


def test_known_rms_of_a_two_level_offset():
    t = np.arange(4.0)
    y = np.array([0.0, 2.0, 0.0, 2.0])
    x = np.array([1.0, 2.0, 3.0, 4.0])
    m = compute_metrics(t, x, y, np.zeros(4), np.array([[10.0, 0.0]]), start_xy_L=(0, 0))
    assert m["rms_cte_L"] == pytest.approx(math.sqrt(2.0))
    assert m["max_cte_L"] == pytest.approx(2.0)


def test_distance_to_the_polyline_at_corners_and_ends():
    poly = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])   # north, then east
    pts = np.array([[5.0, -2.0],     # 2 L beside the first leg
                    [12.0, -1.0],    # beyond the corner: nearest point is the vertex
                    [10.0, 5.0],     # on the second leg
                    [-3.0, 4.0],     # before the start: distance to the start, 5
                    [10.0, 14.0],    # past the end: 4
                    [8.0, 5.0]])     # inside the corner: 2 to the second leg
    d = path_cross_track_error_L(pts, poly)
    np.testing.assert_allclose(d, [2.0, math.sqrt(5.0), 0.0, 5.0, 4.0, 2.0])
    s = path_cross_track_error_L(pts, poly, signed=True)
    assert s[0] == pytest.approx(-2.0)       # west of a northbound leg = port
    assert s[5] == pytest.approx(2.0)        # south of an eastbound leg = starboard
    np.testing.assert_allclose(np.abs(s), d)


def test_single_vertex_polyline_is_the_distance_to_the_point():
    d = path_cross_track_error_L(np.array([[3.0, 4.0]]), np.array([[0.0, 0.0]]))
    assert d[0] == pytest.approx(5.0)


def test_chunked_distance_matches_brute_force(monkeypatch):
    rng = np.random.default_rng(3)
    pts = rng.uniform(-20, 20, size=(200, 2))
    poly = rng.uniform(-20, 20, size=(7, 2))
    monkeypatch.setattr(mod, "_CHUNK", 37)
    d = path_cross_track_error_L(pts, poly)
    dense = np.concatenate([a + np.linspace(0, 1, 5001)[:, None] * (b - a)
                            for a, b in zip(poly[:-1], poly[1:])])
    brute = np.min(np.hypot(pts[:, None, 0] - dense[None, :, 0],
                            pts[:, None, 1] - dense[None, :, 1]), axis=1)
    np.testing.assert_allclose(d, brute, atol=6e-3)


def test_rudder_effort_of_a_ramp_and_a_constant():
    t = np.linspace(0.0, 10.0, 101)                 # 10 s
    ramp = np.radians(np.linspace(0.0, 10.0, 101))  # 0 -> 10 deg at 1 deg/s
    xy = np.column_stack((np.linspace(0, 1, 101), np.zeros(101)))
    m = compute_metrics(t, xy[:, 0], xy[:, 1], ramp, np.array([[1.0, 0.0]]))
    assert m["mean_abs_rudder_deg"] == pytest.approx(5.0)
    assert m["max_abs_rudder_deg"] == pytest.approx(10.0)
    assert m["rudder_tv_deg"] == pytest.approx(10.0)
    assert m["rudder_rate_rms_deg_s"] == pytest.approx(1.0)
    const = np.full(101, math.radians(-7.0))
    m = compute_metrics(t, xy[:, 0], xy[:, 1], const, np.array([[1.0, 0.0]]))
    assert m["mean_abs_rudder_deg"] == pytest.approx(7.0)
    assert m["rudder_tv_deg"] == pytest.approx(0.0)
    assert m["rudder_rate_rms_deg_s"] == pytest.approx(0.0)


def test_rudder_total_variation_counts_both_directions():
    t = np.arange(5.0)
    delta = np.radians([0.0, 10.0, -10.0, -10.0, 5.0])
    m = compute_metrics(t, np.arange(5.0), np.zeros(5), delta, np.array([[4.0, 0.0]]))
    assert m["rudder_tv_deg"] == pytest.approx(10.0 + 20.0 + 0.0 + 15.0)
    assert m["rudder_rate_rms_deg_s"] == pytest.approx(math.sqrt((100 + 400 + 0 + 225) / 4))


def test_waypoints_reached_in_order_and_completion_time():
    wp = np.array([[5.0, 0.0], [5.0, 5.0]])
    t = np.arange(11.0)
    x = np.array([0, 1, 2, 3, 4, 5, 5, 5, 5, 5, 5.0])
    y = np.array([0, 0, 0, 0, 0, 0, 1, 2, 3, 4, 5.0])
    m = compute_metrics(t, x, y, np.zeros(11), wp)
    assert m["waypoints_reached"] == 2 and m["n_waypoints"] == 2 and m["completed"]
    assert m["time_to_last_waypoint_s"] == pytest.approx(10.0)
    assert m["rms_cte_L"] == pytest.approx(0.0)
    # the same points visited in the other order: wp1 after wp2 does not count wp2
    assert waypoints_reached(np.column_stack((x, y))[::-1], wp)[0] == 1


def test_a_missed_waypoint_does_not_stop_the_count():
    wp = np.array([[5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])
    # passes 2 L from the first waypoint, then hits the other two
    pts = np.array([[0, 0], [3, 0], [3, 2], [5, 5], [2.5, 5], [0, 5.0]])
    n, last = waypoints_reached(pts, wp, tolerance_L=0.5)
    assert n == 2 and last == 5
    assert waypoints_reached(pts, wp, tolerance_L=2.5)[0] == 3


def test_start_defaults_to_the_first_sample():
    t = np.arange(3.0)
    x = np.array([0.0, 1.0, 2.0])
    y = np.array([1.0, 1.0, 1.0])
    wp = np.array([[2.0, 1.0]])
    assert compute_metrics(t, x, y, np.zeros(3), wp)["rms_cte_L"] == pytest.approx(0.0)
    m = compute_metrics(t, x, y, np.zeros(3), wp, start_xy_L=(0.0, 0.0))
    assert m["rms_cte_L"] > 0.1


@pytest.mark.parametrize("kwargs, words", [
    (dict(time_s=[0.0, 1.0, 2.0], x_L=[0.0, 1.0]), "samples"),
    (dict(time_s=[0.0, 2.0, 1.0]), "increasing"),
    (dict(x_L=[0.0, np.nan, 1.0]), "non-finite"),
    (dict(time_s=[0.0], x_L=[0.0], y_L=[0.0], rudder_rad=[0.0]), "at least 2"),
    (dict(waypoints_L=np.zeros((0, 2))), "waypoints_L"),
])
def test_bad_inputs_are_refused(kwargs, words):
    args = dict(time_s=[0.0, 1.0, 2.0], x_L=[0.0, 1.0, 2.0], y_L=[0.0, 0.0, 0.0],
                rudder_rad=[0.0, 0.0, 0.0], waypoints_L=np.array([[3.0, 0.0]]))
    args.update(kwargs)
    with pytest.raises(ValueError, match=words):
        compute_metrics(**args)


def test_heading_error_is_relative_to_the_nearest_segment():
    from kcs_guidance.metrics import path_heading_error_rad

    poly = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])   # north, then east
    pts = np.array([[5.0, 1.0], [5.0, -1.0], [12.0, 5.0], [9.0, 5.0]])
    psi = np.radians([0.0, 10.0, 80.0, -170.0])
    err = np.degrees(path_heading_error_rad(pts, psi, poly))
    # On the northbound leg: psi itself; on the eastbound leg: psi - 90 deg, wrapped.
    np.testing.assert_allclose(err, [0.0, 10.0, -10.0, 100.0], atol=1e-12)
    with pytest.raises(ValueError):
        path_heading_error_rad(pts, psi[:2], poly)
