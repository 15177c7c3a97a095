"""Waypoint manager: errors, switching rule, finished state (kcs_guidance.waypoints)."""

import math

import numpy as np
import pytest

from kcs_guidance.paths import PathError
from kcs_guidance.waypoints import (BatchedWaypointManager, WaypointManager,
                                    course_over_ground_rad, path_geometry, path_geometry_batch)

EAST_THEN_NORTH = np.array([[0.0, 10.0], [10.0, 10.0]])   # start (0, 0): east, then north


def _manager(radius=2.0, final=0.5, wp=EAST_THEN_NORTH, start=(0.0, 0.0)):
    wm = WaypointManager(switch_radius_L=radius, final_radius_L=final)
    wm.reset(wp, start)
    return wm


def test_errors_on_the_first_segment_signs_and_values():
    wm = _manager()
    # first segment runs east (pi_p = pi/2); north of it is to port, south to starboard
    e = wm.update(1.0, 3.0)
    assert e.active_index == 0
    assert e.path_angle_rad == pytest.approx(math.pi / 2)
    assert e.along_track_L == pytest.approx(3.0)
    assert e.cross_track_error_L == pytest.approx(-1.0)          # 1 L to port
    assert wm.update(-1.0, 3.0).cross_track_error_L == pytest.approx(1.0)  # to starboard
    assert e.distance_to_waypoint_L == pytest.approx(math.hypot(1.0, 7.0))
    assert e.segment_length_L == pytest.approx(10.0)
    assert not e.finished and not e.switched


def test_switch_by_circle_of_acceptance_exactly_at_the_radius():
    wm = _manager(radius=2.0)
    ys = np.arange(0.0, 10.0, 0.05)
    switched_at = None
    for y in ys:
        e = wm.update(0.0, float(y))
        if e.switched:
            switched_at = y
            break
    assert switched_at == pytest.approx(8.0, abs=0.051)   # first sample with |p - wp1| <= 2
    assert wm.active_index == 1
    # after the switch the errors are those of the second segment (north, from wp1)
    assert e.path_angle_rad == pytest.approx(0.0)
    assert e.cross_track_error_L == pytest.approx(switched_at - 10.0)


def test_switch_by_passing_the_normal_when_the_circle_is_missed():
    # the ship runs 3 L north of the first segment: never within 2 L of wp1
    wm = _manager(radius=2.0)
    ys = np.arange(0.0, 12.0, 0.05)
    switched_at = None
    for y in ys:
        e = wm.update(-3.0, float(y))
        if e.switched:
            switched_at = y
            break
    assert switched_at is not None
    assert switched_at == pytest.approx(10.0, abs=0.051)   # the normal through wp1 is y = 10
    assert math.hypot(-3.0 - 0.0, switched_at - 10.0) > 2.0


def test_finished_on_the_last_waypoint_and_errors_keep_the_last_segment():
    wm = _manager(radius=2.0, final=0.5)
    wm.update(0.0, 8.5)                      # switch to wp2
    assert wm.active_index == 1
    assert not wm.update(9.0, 10.0).finished  # 1 L short of the final 0.5 L circle
    e = wm.update(9.6, 10.1)
    assert e.finished and wm.finished
    assert wm.n_reached == 2
    e2 = wm.update(12.0, 10.0)
    assert e2.active_index == 1 and e2.finished
    assert e2.path_angle_rad == pytest.approx(0.0)
    assert e2.along_track_L == pytest.approx(12.0)


def test_several_waypoints_in_one_update():
    wp = np.array([[0.0, 5.0], [0.0, 10.0], [0.0, 15.0]])
    wm = _manager(radius=1.0, wp=wp)
    e = wm.update(0.0, 14.8)                 # beyond wp1 and wp2, within 0.5 L of wp3
    assert e.finished and e.switched
    assert wm.n_reached == 3


def test_single_waypoint_path():
    wm = _manager(wp=np.array([[10.0, 10.0]]))
    e = wm.update(0.0, 0.0)
    assert e.path_angle_rad == pytest.approx(math.pi / 4)
    assert e.cross_track_error_L == pytest.approx(0.0)
    assert wm.update(9.8, 9.9).finished


def test_infeasible_radius_and_bad_paths_are_refused():
    with pytest.raises(ValueError, match="circle of acceptance"):
        _manager(radius=6.0, wp=np.array([[0.0, 5.0], [0.0, 30.0]]))
    with pytest.raises(PathError):
        _manager(wp=np.array([[0.0, 0.0], [0.0, 5.0]]))   # first waypoint on the start
    with pytest.raises(ValueError):
        WaypointManager(switch_radius_L=0.0)
    with pytest.raises(RuntimeError):
        WaypointManager().update(0.0, 0.0)
    with pytest.raises(ValueError):
        _manager().update(math.nan, 0.0)


def test_reset_starts_over():
    wm = _manager()
    wm.update(0.0, 9.0)
    assert wm.active_index == 1
    wm.reset(EAST_THEN_NORTH, (0.0, 0.0))
    assert wm.active_index == 0 and not wm.finished
    np.testing.assert_allclose(wm.waypoints_L, EAST_THEN_NORTH)
    np.testing.assert_allclose(wm.start_xy_L, [0.0, 0.0])


def test_course_error_wraps_across_pi():
    wm = _manager(wp=np.array([[-10.0, 0.0]]))     # path due south: pi_p = +-pi
    assert abs(wm.path_angle_rad) == pytest.approx(math.pi)
    assert wm.course_error_rad(math.radians(-179.0)) == pytest.approx(math.radians(1.0))
    assert wm.course_error_rad(math.radians(179.0)) == pytest.approx(math.radians(-1.0))
    assert wm.course_error_rad(math.radians(181.0 + 720.0)) == pytest.approx(math.radians(1.0))
    assert -math.pi <= wm.course_error_rad(7.0) < math.pi


def test_course_over_ground_adds_the_sideslip():
    assert course_over_ground_rad(0.0, 1.0, 0.0) == pytest.approx(0.0)
    assert course_over_ground_rad(0.0, 1.0, 1.0) == pytest.approx(math.pi / 4)  # v > 0: east
    assert course_over_ground_rad(math.pi - 0.1, 1.0, 0.2) == pytest.approx(
        math.pi - 0.1 + math.atan(0.2) - 2 * math.pi)


def _random_paths(rng, r, m):
    """r random paths of m waypoints [L] turning up to 90 deg, segments 3-12 L."""
    heading = rng.uniform(-math.pi, math.pi, (r, 1)) + np.cumsum(
        rng.uniform(-math.pi / 2, math.pi / 2, (r, m)), axis=1)
    step = rng.uniform(3.0, 12.0, (r, m, 1)) * np.stack((np.cos(heading), np.sin(heading)), 2)
    return np.cumsum(step, axis=1)


@pytest.mark.parametrize("m", [1, 4])
def test_batched_reset_equals_resets_one_ship_at_a_time(m):
    """``reset_rows`` (one geometry pass for R paths) leaves every array of the manager as R
    calls of ``reset`` do, bit for bit, and the errors of the next update are the same."""
    rng = np.random.default_rng(m)
    paths = _random_paths(rng, 5, m)
    starts = rng.uniform(-2.0, 2.0, (5, 2))
    rows = np.array([4, 0, 6, 2, 3])
    a, b = BatchedWaypointManager(7, 2.0, 0.5), BatchedWaypointManager(7, 2.0, 0.5)
    a.reset_rows(rows, paths, starts)
    for j, i in enumerate(rows):
        b.reset(int(i), paths[j], starts[j])
    for name in ("_start", "_end", "_angle", "_cos", "_sin", "_length", "_radius",
                 "n_waypoints", "active_index", "finished"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    x, y = rng.uniform(-5, 20, 5), rng.uniform(-5, 20, 5)
    ea, eb = a.update(x, y, rows), b.update(x, y, rows)
    for key in ea:
        np.testing.assert_array_equal(ea[key], eb[key], err_msg=key)
    for j in range(5):            # and the scalar manager's geometry, path by path
        want = path_geometry(paths[j], starts[j], 2.0, 0.5)
        got = path_geometry_batch(paths[j:j + 1], starts[j:j + 1], 2.0, 0.5)
        for w, g in zip(want, got):
            np.testing.assert_array_equal(g[0], w)


@pytest.mark.parametrize("bad, error, match", [
    ([[5.0, 0.0], [5.0, 0.0]], PathError, "zero-length segment: waypoint 1 and waypoint 2"),
    ([[5.0, 0.0], [math.nan, 3.0]], PathError, "waypoint 2 is not finite"),
    ([[1.0, 0.0], [5.0, 0.0]], ValueError, "segment 1 is 1 L long, not longer than the circle"),
])
def test_a_bad_path_in_a_batch_is_refused_with_its_own_message_and_nothing_changes(
        bad, error, match):
    paths = np.array([[[10.0, 0.0], [10.0, 10.0]], bad, [[0.0, 8.0], [8.0, 8.0]]])
    mgr = BatchedWaypointManager(3, 2.0, 0.5, max_waypoints=2)
    before = mgr._start.copy()
    with pytest.raises(error, match=match):
        mgr.reset_rows(np.arange(3), paths, np.zeros((3, 2)))
    with pytest.raises(error, match=match):          # the same words as the one-path check
        path_geometry(np.array(bad), (0.0, 0.0), 2.0, 0.5)
    np.testing.assert_array_equal(mgr._start, before)
    assert not mgr.n_waypoints.any()
