"""The held-out benchmark: its suite is disjoint from training, selection and tuning; the
verdict and frontier logic; the tune_pd refactor (one search, a pick per budget)."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from training.config import ValidationConfig, load_config
from training.evaluation.heldout import (HELDOUT_SEEDS, KINDS, check_heldout, heldout_suite,
                              polyline_from_turns, seeds_in_use)
from training.evaluation.validation import validation_paths

ROOT = Path(__file__).resolve().parents[2]


def test_heldout_seeds_are_disjoint_from_every_training_selection_and_tuning_seed():
    used = seeds_in_use()
    assert 0 in used["training_and_selection"] and ValidationConfig.seed in \
        used["training_and_selection"]
    assert ValidationConfig.seed + 1 in used["training_and_selection"]
    for use, seeds in used.items():
        assert not seeds & set(HELDOUT_SEEDS.values()), use
    check_heldout()


def test_a_config_reusing_a_heldout_seed_is_refused(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump({"seed": 1, "validation": {"seed": HELDOUT_SEEDS["random"]}}))
    with pytest.raises(ValueError, match="held-out seed"):
        check_heldout([f])


def test_no_heldout_path_is_a_validation_path():
    val = []
    for cfg_file in sorted((ROOT / "training" / "configs").glob("ddpg_*.yaml")):
        val += [sc.waypoints_L for sc in validation_paths(load_config(cfg_file).validation)]
    suite = heldout_suite()
    for _, sc in suite:
        for wp in val:
            assert not (wp.shape == sc.waypoints_L.shape and np.allclose(wp, sc.waypoints_L))


def test_suite_has_every_kind_and_is_deterministic():
    a, b = heldout_suite(), heldout_suite()
    assert [k for k, _ in a] == [k for k, _ in b]
    assert all(np.array_equal(x.waypoints_L, y.waypoints_L) for (_, x), (_, y) in zip(a, b))
    assert set(k for k, _ in a) == set(KINDS)
    # sharp corners turn 90..150 deg at every intermediate waypoint
    for kind, sc in a:
        if kind == "sharp_corners":
            d = np.diff(sc.polyline_L, axis=0)
            h = np.arctan2(d[:, 1], d[:, 0])
            turn = np.degrees(np.abs(np.angle(np.exp(1j * np.diff(h)))))
            assert turn.min() >= 90 - 1e-9 and turn.max() <= 150 + 1e-9


def test_polyline_from_turns_u_turn_comes_back():
    wp = polyline_from_turns(0.0, [np.pi / 2, np.pi / 2], [10.0, 4.0, 10.0])
    np.testing.assert_allclose(wp[-1], [0.0, 4.0], atol=1e-12)


def _row(cond, name, group, kind, rms, rudder, done=24):
    return {"condition": cond, "controller": name, "group": group, "kind": kind,
            "seed": None, "rms_cte_L": rms, "mean_abs_rudder_deg": rudder,
            "n_completed": done, "rudder_rate_rms_deg_s": 0.0}


def test_verdict_needs_every_seed_in_every_condition():
    from training.benchmark import verdict
    rows = []
    for cond in ("calm", "wind"):
        rows += [_row(cond, "pd_tuned", "pd_tuned", "pd", 0.3, 8.0)]
        rows += [_row(cond, f"x_s{k}", "x", "learned", 0.2, 7.9) for k in range(3)]
    assert verdict(rows)["moonshot"]
    rows[-1]["mean_abs_rudder_deg"] = 8.1          # one seed uses more rudder in wind
    v = verdict(rows)
    assert not v["moonshot"]
    assert v["groups"]["x"]["conditions"]["wind"]["seeds_beating_reference"] == 2
    rows[-1]["mean_abs_rudder_deg"] = 7.9
    rows[-1]["n_completed"] = 23                   # fewer paths completed is no win
    assert not verdict(rows)["moonshot"]
    assert not verdict([r for r in rows if r["controller"] != "x_s2"])["moonshot"]  # 2 seeds


def test_sea_state_conditions_apply_the_named_sea_and_refuse_unknown_names():
    from kcs_guidance.paths import load_scenario
    from kcs_guidance.runner import run_closed_loop
    from kcs_guidance.controllers import PDILOSController
    from kcs_sim.sea import load_sea_states
    from training.benchmark import in_condition, sea_conditions

    conds = sea_conditions()
    assert [c["name"] for c in conds] == [n for n in load_sea_states() if n != "calm"]
    with pytest.raises(ValueError, match=r"unknown \['bft13'\].*known: calm"):
        sea_conditions(["bft4", "bft13"])
    sc = load_scenario("ellipse_calm")
    (rough,) = sea_conditions(["bft8_c10"])
    moved = in_condition(sc, rough)
    assert moved.sea == load_sea_states()["bft8_c10"] and not moved.is_calm
    assert in_condition(moved, {"name": "calm", "wind_speed_mps": 0.0,
                                "wind_from_deg": 0.0}).sea is None
    # The sea pushes the ship: the same controller on the same path ends elsewhere.
    calm_end = run_closed_loop(sc, PDILOSController(), max_time_nd=20.0).states_nd[-1]
    rough_end = run_closed_loop(moved, PDILOSController(), max_time_nd=20.0).states_nd[-1]
    from kcs_sim.model import X, Y
    assert np.hypot(calm_end[X] - rough_end[X], calm_end[Y] - rough_end[Y]) > 0.5   # [L]


def test_sea_table_has_one_row_per_sea_state_and_a_column_per_controller():
    from training.benchmark import sea_markdown
    rows = [_row(c, n, g, k, 0.3, 8.0) for c in ("calm", "bft4", "bft8")
            for n, g, k in (("pd_tuned", "pd_tuned", "pd"), ("x_s0", "x", "learned"))]
    groups = [{"condition": c, "group": "x", "rms_cte_L": {"mean": 0.25, "std": 0.01},
               "mean_abs_rudder_deg": {"mean": 7.5}, "n_completed": {"mean": 23.5}}
              for c in ("calm", "bft4", "bft8")]
    lines = sea_markdown({"rows": rows, "groups": groups, "suite": [{}] * 24,
                          "sea_states": ["bft4", "bft8"]})
    table = [ln for ln in lines if ln.startswith("| ")]
    assert table[0] == "| sea state | pd_tuned | x |"
    assert table[1:] == ["| bft4 | 0.300 / 8.0 / 24.0 | 0.250 / 7.5 / 23.5 |",
                         "| bft8 | 0.300 / 8.0 / 24.0 | 0.250 / 7.5 / 23.5 |"]
    assert sea_markdown({"rows": rows, "groups": groups, "suite": [], "sea_states": []}) == []


def test_frontier_points_are_non_dominated():
    from training.benchmark import dominated_by_pd, pd_frontier_points
    rows = [_row("c", "a", "pd", "pd", 0.5, 5.0), _row("c", "b", "f", "pd_frontier", 0.4, 6.0),
            _row("c", "d", "f", "pd_frontier", 0.45, 7.0), _row("c", "e", "f", "pd_frontier",
                                                                   0.3, 8.0)]
    assert [r["controller"] for r in pd_frontier_points(rows)] == ["a", "b", "e"]
    assert dominated_by_pd(_row("c", "l", "l", "learned", 0.42, 6.5), rows)
    assert not dominated_by_pd(_row("c", "l", "l", "learned", 0.35, 6.5), rows)


def test_tune_is_search_then_pick_and_the_frontier_reuses_one_search():
    from training.tune_pd import frontier, pick, search, tune
    paths = validation_paths(ValidationConfig(n_paths=1, n_waypoints=3))
    record = search(paths, 4, seed=3)
    out = tune(paths, 4, 3, 5.0)
    assert out["best"]["trial"] == pick(record, 5.0)["trial"]
    assert out["best"]["config"] == pick(record, 5.0)["config"]
    f = frontier(record, [0.0, 100.0])
    assert f[1]["val_rms_cte_L"] == min(r["rms_cte_L"] for r in record if r["all_completed"])
    # budget 0 minimises rms + rudder, budget 100 rms alone: the first uses no more rudder
    assert f[0]["val_mean_abs_rudder_deg"] <= f[1]["val_mean_abs_rudder_deg"]


def test_evaluate_scenario_files_one_row_per_scenario_and_controller(capsys):
    import json

    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from training.evaluate import main
    s = ROOT / "ros2_ws" / "src" / "kcs_guidance" / "scenarios"
    files = [str(s / "quadrant_1.yaml"), str(s / "ellipse_wind.yaml")]
    assert main(["--json", "--controllers", "pd", "ddpg", "--scenario-files", *files]) == 0
    cases = json.loads(capsys.readouterr().out)["cases"]
    assert [(c["path"], c["controller"]) for c in cases] == [
        ("quadrant_1", "pd"), ("quadrant_1", "ddpg"), ("ellipse_wind", "pd"),
        ("ellipse_wind", "ddpg")]
    assert cases[2]["wind"] != "calm" and cases[0]["wind"] == "calm"
    ref = run_closed_loop(files[1], PDILOSController()).metrics
    assert cases[2]["rms_cte_L"] == ref["rms_cte_L"]
    assert cases[2]["mean_abs_rudder_deg"] == ref["mean_abs_rudder_deg"]


def test_evaluate_scenario_files_bad_file_exits_2_naming_it(tmp_path, capsys):
    from training.evaluate import main
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\npath:\n  generator: nope\n")
    assert main(["--scenario-files", str(bad)]) == 2
    assert str(bad) in capsys.readouterr().err


@pytest.mark.slow
def test_evaluate_scenario_files_runs_every_controller_the_nmpc_and_the_preview_policy(capsys):
    import json

    from kcs_drl_agent.controller import DDPGController, resolve_policy
    from kcs_guidance.runner import run_closed_loop
    from training.evaluate import main
    names = ["pd", "pd_tuned", "pd_wheelover", "nmpc", "ddpg", "preview"]
    quadrant = str(ROOT / "ros2_ws" / "src" / "kcs_guidance" / "scenarios" / "quadrant_2.yaml")
    assert main(["--json", "--controllers", *names, "--policy", "groups/sac_preview_s1",
                 "--scenario-files", quadrant]) == 0
    cases = {c["controller"]: c for c in json.loads(capsys.readouterr().out)["cases"]}
    assert sorted(cases) == sorted(names)
    assert all(math.isfinite(c["rms_cte_L"]) for c in cases.values())
    for name, model in (("preview", "preview"), ("ddpg", "groups/sac_preview_s1")):
        ref = run_closed_loop(quadrant, DDPGController.from_file(resolve_policy(model)))
        assert cases[name]["rms_cte_L"] == ref.metrics["rms_cte_L"]


@pytest.mark.slow
def test_the_suite_in_two_processes_gives_the_rows_of_one():
    from training.benchmark import (build_entries, conditions_from, run_suite,
                                    run_suite_in_processes)
    entry_args = (None, {}, False, ["pd", "ddpg"])
    suite = heldout_suite()[:2]
    conditions = conditions_from(["calm", "bft6_c10"])
    one = run_suite(build_entries(*entry_args), conditions, suite)
    two = run_suite_in_processes(entry_args, conditions, suite, 2)
    drop = (lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows])
    assert drop(one) == drop(two) and len(one) == 4
