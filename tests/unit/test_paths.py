"""Paths of the paper, scenario files and their validation (kcs_guidance.paths)."""

import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from kcs_guidance.paths import (PathError, Scenario, ScenarioError, eight_waypoints,
                                ellipse_waypoints, list_scenarios, load_scenario, polyline_L,
                                quadrant_waypoints, scenario_dirs, scenario_from_dict,
                                validate_waypoints)

PAPER_CASES = ("quadrant_1", "quadrant_2", "quadrant_3", "quadrant_4", "ellipse_calm",
               "ellipse_wind", "eight_calm", "eight_wind")

GOOD = """\
name: t
path:
  waypoints_L: [[10.0, 0.0], [10.0, 10.0]]
start: {x_L: 0.0, y_L: 0.0, psi_deg: 0.0, u_nd: 1.0}
wind: {speed_mps: 5.0, from_deg: 45.0}
"""


def _write(tmp_path: Path, text: str, name: str = "case.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ------------------------------------------------------------------ generators
@pytest.mark.parametrize("q, sign", [(1, (1, 1)), (2, (-1, 1)), (3, (-1, -1)), (4, (1, -1))])
def test_quadrant_waypoints_are_the_papers(q, sign):
    wp = quadrant_waypoints(q)
    assert wp.shape == (1, 2)
    assert wp[0] == pytest.approx([10.0 * sign[0], 10.0 * sign[1]])


@pytest.mark.parametrize("bad", [0, 5, True, 1.5])
def test_quadrant_refuses_bad_numbers(bad):
    with pytest.raises(ValueError):
        quadrant_waypoints(bad)


def test_ellipse_points_lie_on_the_ellipse_and_close_on_the_start():
    wp = ellipse_waypoints()
    assert wp.shape == (14, 2)        # the paper's 15 points minus the start
    assert ((wp[:, 0] / 14.0) ** 2 + (wp[:, 1] / 10.0) ** 2) == pytest.approx(np.ones(14))
    assert wp[-1] == pytest.approx([14.0, 0.0])
    # start (14 L, 0) heading pi/2 (east): the first waypoint lies east, the loop is clockwise
    assert wp[0, 1] > 0.0
    full = polyline_L((14.0, 0.0), wp)
    d = np.diff(full, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    # NED: heading = atan2(dy, dx), so a positive x-y cross product = turning to starboard
    assert (cross > 0.0).all()


def test_eight_two_circles_through_the_origin_turned_opposite_ways():
    wp = eight_waypoints()
    assert wp.shape == (22, 2)        # the paper's 23 points minus the start
    first, second = wp[:11], wp[11:]
    assert np.hypot(first[:, 0], first[:, 1] - 9.0) == pytest.approx(np.full(11, 9.0))
    assert np.hypot(second[:, 0], second[:, 1] + 9.0) == pytest.approx(np.full(11, 9.0))
    assert first[-1] == pytest.approx([0.0, 0.0]) and second[-1] == pytest.approx([0.0, 0.0])
    assert (first[:, 1] >= 0.0).all() and (second[:, 1] <= 0.0).all()
    full = polyline_L((0.0, 0.0), wp)
    d = np.diff(full, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    assert (cross[:10] > 0.0).all()   # starboard circle (heading grows)
    assert (cross[11:] < 0.0).all()   # port circle
    # the first leg leaves the origin to the north (the start heading 0)
    assert wp[0, 0] > abs(wp[0, 1])


def test_generators_refuse_bad_parameters():
    with pytest.raises(ValueError):
        ellipse_waypoints(n_points=3)
    with pytest.raises(ValueError):
        eight_waypoints(n_points=22)          # must be odd
    with pytest.raises(ValueError):
        eight_waypoints(radius_L=-1.0)


# ------------------------------------------------------------------ validate_waypoints
def test_validate_waypoints_accepts_one_waypoint_and_returns_a_copy():
    src = [[3.0, 4.0]]
    wp = validate_waypoints(src, start_xy_L=(0.0, 0.0))
    assert wp.shape == (1, 2) and wp.dtype == float
    wp[0, 0] = 99.0
    assert src[0][0] == 3.0


@pytest.mark.parametrize("wp, start, words", [
    (np.zeros((0, 2)), None, "at least one"),
    ([[1.0, 2.0, 3.0]], None, "shape"),
    ([[1.0, np.nan]], None, "not finite"),
    ([[1.0, np.inf], [2.0, 2.0]], None, "waypoint 1"),
    ([[1.0, 1.0], [1.0, 1.0]], None, "zero-length"),
    ([[0.0, 0.0], [5.0, 0.0]], (0.0, 0.0), "start position"),
    ([["a", 1.0]], None, "numbers"),
])
def test_validate_waypoints_refuses(wp, start, words):
    with pytest.raises(PathError, match=words):
        validate_waypoints(wp, start_xy_L=start)


# ------------------------------------------------------------------ scenario files
def test_every_paper_case_has_a_scenario_file_that_loads():
    names = list_scenarios()
    for case in PAPER_CASES:
        assert case in names
        sc = load_scenario(case)
        assert isinstance(sc, Scenario) and sc.name == case
        assert sc.waypoints_L.ndim == 2 and sc.waypoints_L.shape[1] == 2
        assert sc.start_u_nd == 1.0


def test_paper_scenarios_have_the_papers_start_poses_and_paths():
    e = load_scenario("ellipse_calm")
    assert (e.start_x_L, e.start_y_L, e.start_psi_rad) == pytest.approx((14.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(e.waypoints_L, ellipse_waypoints())
    assert e.is_calm
    w = load_scenario("eight_wind")
    assert (w.start_x_L, w.start_y_L, w.start_psi_rad) == pytest.approx((0.0, 0.0, 0.0))
    np.testing.assert_allclose(w.waypoints_L, eight_waypoints())
    assert w.wind_speed_mps > 0.0 and not w.is_calm
    q = load_scenario("quadrant_3")
    np.testing.assert_allclose(q.waypoints_L, [[-10.0, -10.0]])
    assert q.polyline_L.shape == (2, 2)


def test_scenario_waypoints_are_read_only():
    sc = load_scenario("ellipse_calm")
    with pytest.raises(ValueError):
        sc.waypoints_L[0, 0] = 1.0


def test_scenario_objects_check_their_path():
    with pytest.raises(PathError, match="start position"):
        Scenario(name="x", waypoints_L=np.array([[0.0, 0.0]]))
    with pytest.raises(PathError, match="finite"):
        Scenario(name="x", waypoints_L=np.array([[1.0, 0.0]]), start_psi_rad=math.nan)
    sc = Scenario(name="x", waypoints_L=[[1.0, 0.0]])
    assert sc.waypoints_L.dtype == float and not sc.waypoints_L.flags.writeable


def test_load_by_path_and_default_name(tmp_path):
    p = _write(tmp_path, GOOD.replace("name: t\n", ""), "my_case.yaml")
    sc = load_scenario(p)
    assert sc.name == "my_case"
    assert sc.waypoints_L.shape == (2, 2)
    assert sc.wind_speed_mps == 5.0 and sc.wind_from_deg == 45.0
    assert sc.source == str(p)
    assert load_scenario(str(p)).name == "my_case"


@pytest.mark.parametrize("text, field, words", [
    (GOOD.replace("[[10.0, 0.0], [10.0, 10.0]]", "[]"), "path.waypoints_L", "at least one"),
    (GOOD.replace("[10.0, 10.0]]", "[10.0, 0.0]]"), "path.waypoints_L", "zero-length"),
    (GOOD.replace("[[10.0, 0.0]", "[[0.0, 0.0]"), "path.waypoints_L", "start position"),
    (GOOD.replace("[10.0, 10.0]]", "[10.0, .nan]]"), "path.waypoints_L[1]", "finite"),
    (GOOD.replace("u_nd: 1.0", "u_nd: .inf"), "start.u_nd", "finite"),
    (GOOD.replace("u_nd: 1.0", "u_nd: -1.0"), "start.u_nd", "ahead"),
    (GOOD.replace("psi_deg: 0.0, ", ""), "start.psi_deg", "missing"),
    (GOOD.replace("start:", "strat:"), "strat", "unknown key"),
    (GOOD.replace("from_deg: 45.0", "from_deg: 45.0, gust_mps: 3"), "wind.gust_mps",
     "unknown key"),
    (GOOD.replace("speed_mps: 5.0", "speed_mps: fast"), "wind.speed_mps", "number"),
    (GOOD.replace("speed_mps: 5.0", "speed_mps: true"), "wind.speed_mps", "number"),
    (GOOD.replace("speed_mps: 5.0", "speed_mps: -2.0"), "wind.speed_mps", "must be in"),
    (GOOD.replace("  waypoints_L", "  generator: ellipse\n  waypoints_L"), "path",
     "exactly one"),
    ("path:\n  generator: spiral\nstart: {x_L: 0, y_L: 0, psi_deg: 0, u_nd: 1}\n",
     "path.generator", "unknown generator"),
    ("path:\n  generator: quadrant\nstart: {x_L: 0, y_L: 0, psi_deg: 0, u_nd: 1}\n",
     "path.quadrant", "missing"),
    ("path:\n  generator: quadrant\n  quadrant: 7\nstart: {x_L: 0, y_L: 0, psi_deg: 0, u_nd: 1}"
     "\n", "path", "quadrant"),
    ("path:\n  generator: eight\n  n_points: 23.0\nstart: {x_L: 0, y_L: 0, psi_deg: 0, u_nd: 1}"
     "\n", "path.n_points", "integer"),
    (GOOD + "name: again\n", "<file>", "duplicate key"),
    ("- just\n- a list\n", "<top level>", "mapping"),
    ("path: [unclosed\n", "<file>", "YAML"),
    (GOOD.replace("start: {x_L: 0.0, y_L: 0.0, psi_deg: 0.0, u_nd: 1.0}\n", ""), "start",
     "missing"),
])
def test_bad_scenario_files_are_refused_naming_file_field_problem(tmp_path, text, field, words):
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    err = info.value
    assert err.source == str(p)
    assert err.field == field
    assert words.lower() in err.problem.lower()
    assert str(p) in str(err) and field in str(err)


def test_unknown_scenario_name_lists_the_known_ones():
    with pytest.raises(ScenarioError, match="ellipse_calm"):
        load_scenario("no_such_case")


def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "absent.yaml")


def test_scenario_from_dict_uses_the_same_rules():
    data = {"path": {"generator": "ellipse"},
            "start": {"x_L": 14.0, "y_L": 0.0, "psi_deg": 90.0, "u_nd": 1.0}}
    sc = scenario_from_dict(data, source="<test>", default_name="e")
    np.testing.assert_allclose(sc.waypoints_L, ellipse_waypoints())
    data["start"]["x_L"] = 0.0
    data["start"]["y_L"] = 0.0
    data["path"] = {"waypoints_L": [[0.0, 0.0]]}
    with pytest.raises(ScenarioError, match="<test>"):
        scenario_from_dict(data, source="<test>")


def test_source_tree_folder_is_searched_first():
    dirs = scenario_dirs()
    import kcs_guidance
    expected = Path(kcs_guidance.__file__).resolve().parent.parent / "scenarios"
    assert dirs[0] == expected


def test_installed_share_folder_is_found_through_ament_index(tmp_path, monkeypatch):
    share = tmp_path / "share" / "kcs_guidance"
    (share / "scenarios").mkdir(parents=True)
    _write(share / "scenarios", GOOD, "only_in_share.yaml")
    pkgs = types.ModuleType("ament_index_python.packages")
    pkgs.get_package_share_directory = lambda name: str(share) if name == "kcs_guidance" \
        else (_ for _ in ()).throw(LookupError(name))
    root = types.ModuleType("ament_index_python")
    root.packages = pkgs
    monkeypatch.setitem(sys.modules, "ament_index_python", root)
    monkeypatch.setitem(sys.modules, "ament_index_python.packages", pkgs)
    assert share / "scenarios" in scenario_dirs()
    assert load_scenario("only_in_share").name == "t"
    assert "only_in_share" in list_scenarios()
