"""Arclength progress along a polyline (kcs_guidance.progress): hand values, monotone progress,
a self-crossing path, the side of a sharp corner, the points ahead, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest

from kcs_guidance.paths import PathError
from kcs_guidance.progress import PathProgress, end_reached

CORNER = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])     # north 10 L, then east 10 L


def _one(path, back=1.0, ahead=3.0) -> PathProgress:
    p = PathProgress(1, back, ahead)
    p.reset_rows([0], [path])
    return p


def _walk(p: PathProgress, xy) -> list[tuple[float, float]]:
    out = []
    for x, y in xy:
        s, e, _ = p.update(None, np.array([x]), np.array([y]))
        out.append((float(s[0]), float(e[0])))
    return out


def test_hand_values_on_a_corner():
    p = _one(CORNER)
    got = _walk(p, [(1.0, 0.5), (3.0, -0.25), (5.5, 0.0), (8.0, 2.0), (10.5, 1.0)])
    np.testing.assert_allclose(got, [(1.0, 0.5), (3.0, -0.25), (5.5, 0.0),
                                     (8.0, 2.0),       # the second leg is beyond the window
                                     (11.0, -0.5)])    # then it: 0.5 L to port of it
    assert p.total_length_L[0] == pytest.approx(20.0)


def test_progress_never_runs_back():
    p = _one(CORNER)
    got = _walk(p, [(2.5, 0.0), (2.0, 0.3), (1.8, -0.3), (3.0, 0.0)])
    assert [s for s, _ in got] == [2.5, 2.5, 2.5, 3.0]
    # astern of the progress, the error is still the distance to the path, with its side
    assert got[1][1] == pytest.approx(0.3) and got[2][1] == pytest.approx(-0.3)


def test_the_window_keeps_a_self_crossing_path_on_its_branch():
    # a loop: north 10, east 5, south-west back across the first leg at (5, 0), on to (2, -3)
    loop = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [2.0, -3.0]])
    p = _one(loop, back=1.0, ahead=3.0)
    s, e = _walk(p, [(x, 0.0) for x in np.arange(0.5, 6.01, 0.5)])[-1]
    assert s == pytest.approx(6.0) and e == pytest.approx(0.0)    # not the crossing branch
    # without a window the crossing at (5, 0) would already be at s = 15 + 5 sqrt(2)
    whole = _one(loop, back=100.0, ahead=100.0)
    s_whole, _ = _walk(whole, [(5.0, 0.2)])[0]
    assert s_whole > 20.0


def test_the_progress_lags_by_at_most_the_window_ahead():
    p = _one(CORNER, ahead=2.0)
    got = _walk(p, [(9.0, -0.5)] * 5)
    assert [s for s, _ in got] == [2.0, 4.0, 6.0, 8.0, 9.0]
    assert got[0][1] == pytest.approx(-math.hypot(7.0, 0.5)) and got[-1][1] == -0.5


def test_outside_a_sharp_corner_is_one_side_whichever_segment_holds_the_vertex():
    # 150 deg turn to starboard at (10, 0): the outside is to port of both legs
    turn = math.radians(150.0)
    sharp = np.array([[0.0, 0.0], [10.0, 0.0],
                      [10.0 + 8.0 * math.cos(turn), 8.0 * math.sin(turn)]])
    for angle_deg in (-40.0, -20.0, 0.0, 20.0, 40.0, 60.0):
        p = _one(sharp, ahead=4.0)
        p.s_L[:] = 9.5
        a = math.radians(angle_deg)
        _, e, _ = p.update(None, np.array([10.0 + 0.7 * math.cos(a)]),
                           np.array([0.7 * math.sin(a) - 0.4]))
        assert e[0] < 0.0, angle_deg


def test_points_ahead_follow_the_arclength_and_go_straight_past_the_end():
    p = PathProgress(2)
    p.reset_rows([0, 1], [CORNER, np.array([[0.0, 0.0], [0.0, 4.0]])])
    p.s_L[:] = [8.5, 0.5]
    p.update(None, np.array([9.0, 0.0]), np.array([0.0, 1.0]))
    pts = p.points_ahead(None, np.array([0.5, 3.0, 20.0]))
    np.testing.assert_allclose(pts[0], [[9.5, 0.0], [10.0, 2.0], [10.0, 19.0]])
    np.testing.assert_allclose(pts[1], [[0.0, 1.5], [0.0, 4.0], [0.0, 21.0]])


def test_rows_are_independent_and_bad_input_is_refused():
    p = PathProgress(3, max_vertices=2)
    p.reset_rows([0, 1, 2], [CORNER, CORNER[:2], CORNER[::-1]])      # grows to 2 segments
    s, e, j = p.update(np.array([2]), np.array([10.0]), np.array([7.0]))
    assert (s[0], e[0], j[0]) == (pytest.approx(3.0), pytest.approx(0.0, abs=1e-12), 0)
    assert p.s_L.tolist() == [0.0, 0.0, 3.0]
    with pytest.raises(PathError):
        p.reset_rows([0], [np.array([[0.0, 0.0]])])
    with pytest.raises(PathError):
        p.reset_rows([0], [np.array([[0.0, 0.0], [0.0, 0.0]])])
    with pytest.raises(ValueError, match="finite"):
        p.update(None, np.array([np.nan, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(ValueError, match="window_ahead_L"):
        PathProgress(1, 1.0, 0.0)
    with pytest.raises(ValueError, match="window_back_L"):
        PathProgress(1, -1.0, 2.0)


def test_the_end_by_progress_past_the_normal_or_inside_the_last_circle():
    # hand values of end_reached: length 20 L, last segment from s = 10 L, circle 0.5 L
    assert end_reached(20.0, 20.0, 10.0, 3.0, 0.5)               # the end's normal passed
    assert end_reached(19.7, 20.0, 10.0, 0.4, 0.5)               # inside the circle, last leg
    assert not end_reached(19.0, 20.0, 10.0, 1.0, 0.5)           # short of both
    assert not end_reached(9.0, 20.0, 10.0, 0.4, 0.5)            # a circle hit from leg one
    got = end_reached(np.array([20.0, 19.0]), 20.0, 10.0, np.array([3.0, 1.0]), 0.5)
    np.testing.assert_array_equal(got, [True, False])


def test_a_ship_that_cuts_the_last_corner_wide_still_ends_the_path():
    # a U-turn path whose middle waypoint the ship passes 2 L inside: no circle of acceptance
    # of 1 L holds it, but the progress runs past the end of the last leg
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0]])
    p = _one(path)
    track = [(x, 0.0) for x in np.arange(0.5, 8.5, 0.5)] + [(8.5, 1.0), (8.5, 2.5)] + \
        [(x, 4.2) for x in np.arange(8.0, -1.0, -0.5)]
    ended = []
    for x, y in track:
        p.update(None, np.array([x]), np.array([y]))
        ended.append(bool(p.end_reached(None, np.array([x]), np.array([y]), 0.5)[0]))
    first = ended.index(True)
    assert track[first][0] <= 0.5 and all(ended[first:]) and not any(ended[:first])
