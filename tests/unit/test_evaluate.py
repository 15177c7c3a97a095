"""Evaluation, validation paths and PD tuning helpers (training/evaluate.py, validation.py,
tune_pd.py)."""
import math

import numpy as np
import pytest

from training.evaluate import _table, CASES, evaluate, ratios
from kcs_guidance.controllers import PDILOSController
from training.tune_pd import score, tune
from training.evaluation.validation import random_paths


def test_random_paths_are_seeded_and_in_range():
    a = random_paths(5, 3, 4, 5.0, 10.0, 60.0)
    b = random_paths(5, 3, 4, 5.0, 10.0, 60.0)
    c = random_paths(6, 3, 4, 5.0, 10.0, 60.0)
    assert all(np.array_equal(x.waypoints_L, y.waypoints_L) for x, y in zip(a, b))
    assert not np.array_equal(a[0].waypoints_L, c[0].waypoints_L)
    for sc in a:
        seg = np.hypot(*np.diff(sc.polyline_L, axis=0).T)
        assert sc.waypoints_L.shape == (4, 2) and np.all((seg >= 5.0) & (seg <= 10.0))
        # turns between consecutive segments within +-60 deg
        d = np.diff(sc.polyline_L, axis=0)
        ang = np.arctan2(d[:, 1], d[:, 0])
        turn = np.degrees(np.angle(np.exp(1j * np.diff(ang))))
        assert np.all(np.abs(turn) <= 60.0 + 1e-9)


@pytest.mark.slow
def test_evaluate_reports_every_case_and_the_success_rate():
    # Two test paths and one sea state (the default, every sea state on 20 test paths, took
    # over 2 minutes of the suite and its figures are the README's command's, not a test's).
    out = evaluate(controllers=("pd", "ddpg"), episodes=20, test_paths=2,
                   sea_states=("bft6_c05",))
    assert len(out["cases"]) == 2 * len(CASES)
    keys = {"path", "wind", "controller", "completed", "rms_cte_L", "max_cte_L",
            "mean_abs_rudder_deg", "rudder_rate_rms_deg_s", "time_s"}
    assert all(keys <= set(c) for c in out["cases"])
    assert {c["path"] for c in out["cases"]} == {"quadrant_1", "quadrant_2", "quadrant_3",
                                                 "quadrant_4", "ellipse", "eight"}
    assert {c["wind"] for c in out["cases"]} == {"calm", "wind"}
    rw = out["random_waypoints"]
    assert rw["episodes"] == 20 and 0.0 <= rw["success_rate"] <= 1.0
    assert "ellipse_calm_ddpg_over_pd" in out["ratios"]
    pd_q = [c for c in out["cases"] if c["controller"] == "pd" and c["path"].startswith("q")]
    assert all(c["completed"] for c in pd_q)
    tp = out["test_paths"]
    assert tp["n_paths"] == 2 and set(tp["controllers"]) == {"pd", "ddpg"}
    assert all(0 <= r["n_completed"] <= 2 for r in tp["controllers"].values())
    sea = out["sea_states"]
    assert sea["sea_states"] == ["bft6_c05"] and sea["n_test_paths"] == 2
    for ctrl in ("pd", "ddpg"):
        entry = sea["controllers"][ctrl]["bft6_c05"]
        assert set(entry) == {"ellipse", "eight", "test_paths"}
        assert entry["test_paths"]["n_paths"] == 2
    # The sea pushes the ship: PD-ILOS follows the ellipse worse in Beaufort 6 with a current
    # than in calm water (0.226 against 0.203 L when written).
    calm_pd = next(c for c in out["cases"] if (c["path"], c["wind"], c["controller"])
                   == ("ellipse", "calm", "pd"))
    assert sea["controllers"]["pd"]["bft6_c05"]["ellipse"]["rms_cte_L"] > calm_pd["rms_cte_L"]
    _assert_fault_table_is_training_faults(out["faults"])


def _assert_fault_table_is_training_faults(faults: dict) -> None:
    """evaluate's fault section: PD-ILOS and DDPG under latency 0/1/3 steps and 10 % drops,
    the very rows `python -m training.faults --json` prints."""
    import contextlib
    import io
    import json

    from training import faults as tf

    assert {(r["controller"], r["condition"]) for r in faults["rows"]} == {
        (c, label) for c in ("pd", "ddpg") for label in
        ("none", "latency 1 step", "latency 3 steps", "10 % drops")}
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert tf.main(["--json"]) == 0
    assert json.loads(json.dumps(faults["rows"])) == json.loads(printed.getvalue())
    assert tf.table(faults["rows"]) in _table({"cases": [], "faults": faults})


def test_ratios_divide_rms_cte():
    cases = [{"path": "ellipse", "wind": "calm", "controller": "ddpg", "rms_cte_L": 0.2},
             {"path": "ellipse", "wind": "calm", "controller": "pd", "rms_cte_L": 0.4}]
    assert ratios(cases) == {"ellipse_calm_ddpg_over_pd": 0.5}


def test_tuning_score_and_search():
    ok = {"all_completed": True, "rms_cte_L": 0.3, "mean_abs_rudder_deg": 10.0}
    assert score(ok, 12.0) == pytest.approx(0.3)
    assert score(ok, 8.0) == pytest.approx(2.3)
    assert score(dict(ok, all_completed=False), 12.0) == math.inf
    paths = random_paths(1, 1, 2, 5.0, 6.0, 30.0)
    out = tune(paths, trials=2, seed=0, budget_deg=30.0)
    assert out["record"][0]["kp"] == PDILOSController().config.kp   # trial 0 = paper's
    assert out["best"]["score"] == min(r["score"] for r in out["record"])
