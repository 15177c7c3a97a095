"""Tune PD-ILOS (gains, lookahead, integral gain, switching radius) on validation paths.

    python -m training.tune_pd [--config training/configs/ddpg_paper.yaml] [--trials 300]
        [--seed 0] [--rudder-budget-deg X | --policy PATH] [--out training/configs/pd_tuned.yaml]
        [--switching-rule acceptance|wheel_over]
    python -m training.tune_pd --frontier-budgets-deg 3 4 5 6 8 10
        [--frontier-out training/configs/pd_frontier.yaml]

Seeded random search (the paper's setting is always trial 0) on the validation paths of the
config (``validation`` section: seeded random multi-waypoint paths, calm; never the ellipse or
eight). Objective: mean RMS cross-track error over the paths
(``kcs_guidance.metrics`` via ``kcs_guidance.runner.run_closed_loop``), with every path
completed, at matched rudder effort: a candidate whose mean |rudder| exceeds the budget is
penalised by 1 L per degree over. The budget is ``--rudder-budget-deg`` or, by default, the
mean |rudder| of the DDPG policy (``--policy``, default the shipped one) on the same paths.

Search ranges: kp U[1, 6], kd U[1, 12], lookahead_L U[1, 4], kappa U[0, 0.4],
switch_radius_L U[0.75, 3] (and below the shortest segment). Writes the best config
(``pd_ilos``: PDILOSConfig fields) and the search record to ``--out``.

``--switching-rule wheel_over`` (the ``pd_wheelover`` controller, ``pd_wheelover.yaml``): the
waypoints are passed at their wheel-over distance R tan(theta/2) + lag
(``kcs_guidance.wheelover``), so the circle's radius is not searched; instead
wheel_over_rudder_deg U[10, 35] (the rudder whose steady turning radius R is used: a smaller
one means a wider turn, an earlier switch) and wheel_over_lag_L U[0, 1.5]. Trial 0 is the
paper's gains with the rule's defaults (35 deg, 0.2 L).

Frontier (``--frontier-budgets-deg``): the same search once, then the best trial at each
budget (:func:`frontier`), written to ``--frontier-out``; ``python -m training.benchmark``
draws it as the PD-ILOS effort/error frontier on the held-out suite.
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.tune_pd", file=sys.stderr)
    sys.exit(2)

import argparse
import json
import math
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch
import yaml

from training.config import load_config
from kcs_drl_agent.controller import DDPGController
from kcs_guidance.controllers import PDILOSConfig, PDILOSController
from kcs_guidance.waypoints import SWITCHING_RULES
from training.evaluation.protocol_v2 import path_fields
from training.evaluation.validation import run_paths, validation_paths

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FRONTIER = REPO_ROOT / "training" / "configs" / "pd_frontier.yaml"
RANGES = {"kp": (1.0, 6.0), "kd": (1.0, 12.0), "lookahead_L": (1.0, 4.0),
          "kappa": (0.0, 0.4), "switch_radius_L": (0.75, 3.0)}
#: The ranges under the wheel-over rule: the circle is not used, R and the lag are searched.
WHEEL_OVER_RANGES = {**{k: v for k, v in RANGES.items() if k != "switch_radius_L"},
                     "wheel_over_rudder_deg": (10.0, 35.0), "wheel_over_lag_L": (0.0, 1.5)}


def ranges_of(switching_rule: str) -> dict[str, tuple[float, float]]:
    """The search ranges of a switching rule (``kcs_guidance.waypoints.SWITCHING_RULES``)."""
    if switching_rule not in SWITCHING_RULES:
        raise ValueError(f"--switching-rule must be one of {list(SWITCHING_RULES)}, got "
                         f"{switching_rule!r}")
    return WHEEL_OVER_RANGES if switching_rule == "wheel_over" else RANGES


def score(res: dict[str, Any], budget_deg: float) -> float:
    """Mean RMS cte [L] + 1 L per deg of mean |rudder| over budget; inf if a path fails."""
    if not res["all_completed"]:
        return math.inf
    return res["rms_cte_L"] + max(0.0, res["mean_abs_rudder_deg"] - budget_deg)


#: What "every path completed" means in the search: v1 every waypoint within its circle
#: (kcs_guidance.metrics.REACH_TOLERANCE_L), v2 the benchmark protocol's feasible-turn pass
#: distance (docs/benchmark/protocol.md), which a controller that turns on an arc can meet.
COMPLETIONS = ("v1", "v2")


def run_candidate(cfg: PDILOSConfig, paths, completion: str = "v1") -> dict[str, Any]:
    """``run_paths`` of one PD-ILOS config; ``all_completed`` under ``completion``."""
    if completion == "v1":
        return run_paths(lambda: PDILOSController(cfg), paths)
    res = run_paths(lambda: PDILOSController(cfg), paths, per_path=path_fields)
    res["all_completed"] = all(r["completed_v2"] for r in res["paths"])
    return res


def search(paths, trials: int, seed: int, switching_rule: str = SWITCHING_RULES[0],
           completion: str = "v1") -> list[dict[str, Any]]:
    """The seeded random search: one row per trial (trial 0 = the paper's setting).

    Each row: the trial's parameters, its mean RMS cte [L] and mean |rudder| [deg] on
    ``paths``, whether every path completed, and its PDILOSConfig (``config``). The rows do
    not depend on any budget, so one search serves every budget (:func:`pick`, :func:`frontier`).
    ``switching_rule`` picks the rule and its ranges (:func:`ranges_of`).
    """
    ranges = ranges_of(switching_rule)
    rng = np.random.default_rng(seed)
    shortest = min(float(np.min(np.hypot(*np.diff(sc.polyline_L, axis=0).T))) for sc in paths)
    record = []
    for t in range(trials):
        if t == 0:
            params = {k: getattr(PDILOSConfig(), k) for k in ranges}
        else:
            params = {k: float(rng.uniform(*r)) for k, r in ranges.items()}
            if "switch_radius_L" in params:
                params["switch_radius_L"] = min(params["switch_radius_L"], 0.9 * shortest)
        cfg = PDILOSConfig(**params, switching_rule=switching_rule)
        res = run_candidate(cfg, paths, completion)
        record.append({"trial": t, **{k: round(v, 4) for k, v in params.items()},
                       "rms_cte_L": res["rms_cte_L"],
                       "mean_abs_rudder_deg": res["mean_abs_rudder_deg"],
                       "all_completed": res["all_completed"], "config": asdict(cfg)})
    return record


def pick(record: list[dict[str, Any]], budget_deg: float) -> dict[str, Any]:
    """The first trial of lowest :func:`score` at ``budget_deg`` (the row, with its score)."""
    best = None
    for row in record:
        s = score(row, budget_deg)
        if best is None or s < best["score"]:
            best = dict(row, score=s)
    return best


def tune(paths, trials: int, seed: int, budget_deg: float,
         switching_rule: str = SWITCHING_RULES[0], completion: str = "v1") -> dict[str, Any]:
    """Search and pick at one budget: {"best": row with config, "record": rows}."""
    record = search(paths, trials, seed, switching_rule, completion)
    best = pick(record, budget_deg)
    rows = [dict({k: v for k, v in r.items() if k != "config"}, score=score(r, budget_deg))
            for r in record]
    return {"best": best, "record": rows}


def frontier(record: list[dict[str, Any]], budgets_deg: list[float]) -> list[dict[str, Any]]:
    """PD-ILOS tuned at each rudder budget (one search, :func:`pick` per budget).

    Returns one entry per budget: budget_deg, trial, validation rms_cte_L and
    mean_abs_rudder_deg, and ``pd_ilos`` (PDILOSConfig fields).
    """
    out = []
    for b in budgets_deg:
        best = pick(record, float(b))
        out.append({"budget_deg": float(b), "trial": best["trial"],
                    "val_rms_cte_L": best["rms_cte_L"],
                    "val_mean_abs_rudder_deg": best["mean_abs_rudder_deg"],
                    "pd_ilos": best["config"]})
    return out


def write_frontier(paths, cfg, trials: int, seed: int, budgets_deg: list[float],
                   out: Path) -> int:
    """Search once on the validation paths, write the PD-ILOS frontier YAML to ``out``."""
    t0 = time.perf_counter()
    points = frontier(search(paths, trials, seed), budgets_deg)
    doc = {"description": "PD-ILOS tuned at several mean |rudder| budgets by python -m "
                          "training.tune_pd --frontier-budgets-deg (one seeded random search on "
                          "the validation paths of the config; never the held-out benchmark)",
           "search": {"trials": trials, "seed": seed, "ranges": RANGES,
                      "validation": asdict(cfg.validation),
                      "wall_s": round(time.perf_counter() - t0, 1)},
           "frontier": points}
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    print(json.dumps([{k: v for k, v in p.items() if k != "pd_ilos"} for p in points], indent=2))
    return 0


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(REPO_ROOT / "training/configs/ddpg_paper.yaml"))
    ap.add_argument("--trials", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rudder-budget-deg", type=float, default=None)
    ap.add_argument("--policy", default=None, help="DDPG policy giving the rudder budget")
    ap.add_argument("--out", default=None, help="default: training/configs/pd_tuned.yaml, "
                    "or pd_wheelover.yaml with --switching-rule wheel_over")
    ap.add_argument("--switching-rule", choices=SWITCHING_RULES, default=SWITCHING_RULES[0],
                    help="waypoint switching rule of the tuned controller")
    ap.add_argument("--frontier-budgets-deg", type=float, nargs="+", default=None,
                    help="tune at each of these mean |rudder| budgets instead (one search) and "
                         "write the frontier to --frontier-out")
    ap.add_argument("--frontier-out", default=str(DEFAULT_FRONTIER))
    ap.add_argument("--completion", choices=COMPLETIONS, default="v1",
                    help="what every validation path completed means (v2: the benchmark "
                         "protocol's feasible-turn pass distance)")
    ap.add_argument("--budget-from-pd-tuned", action="store_true",
                    help="rudder budget = pd_tuned's mean |rudder| on the same validation paths")
    return ap


def main(argv: Optional[list[str]] = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    cfg = load_config(args.config)
    paths = validation_paths(cfg.validation)
    wheel_over = args.switching_rule == "wheel_over"
    if args.frontier_budgets_deg:
        if wheel_over:
            ap.error("--frontier-budgets-deg searches the acceptance rule only")
        return write_frontier(paths, cfg, args.trials, args.seed, args.frontier_budgets_deg,
                              Path(args.frontier_out))
    budget = args.rudder_budget_deg
    ddpg_val = None
    if args.budget_from_pd_tuned:
        if budget is not None:
            ap.error("--budget-from-pd-tuned and --rudder-budget-deg exclude each other")
        from training.evaluate import DEFAULT_PD_TUNED, load_pd_tuned
        budget = run_paths(lambda: PDILOSController(load_pd_tuned(DEFAULT_PD_TUNED)),
                           paths)["mean_abs_rudder_deg"]
    if budget is None:
        proto = DDPGController.from_file(args.policy)
        ddpg_val = run_paths(lambda: DDPGController(proto.actor, proto.spec, proto.metadata),
                             paths)
        budget = ddpg_val["mean_abs_rudder_deg"]
    t0 = time.perf_counter()
    out = tune(paths, args.trials, args.seed, budget, args.switching_rule, args.completion)
    best = out["best"]
    doc = {
        "description": "PD-ILOS tuned by python -m training.tune_pd (seeded random search on the "
                       "validation paths of the config, matched rudder effort)"
                       + (", waypoints passed at their wheel-over distance" if wheel_over else ""),
        "pd_ilos": best["config"],
        "search": {"trials": args.trials, "seed": args.seed,
                   "switching_rule": args.switching_rule,
                   "ranges": ranges_of(args.switching_rule),
                   "rudder_budget_deg": budget, "validation": asdict(cfg.validation),
                   "validation_config": Path(args.config).name, "completion": args.completion,
                   "budget_from_pd_tuned": bool(args.budget_from_pd_tuned),
                   "best_trial": best["trial"], "best_rms_cte_L": best["rms_cte_L"],
                   "best_mean_abs_rudder_deg": best["mean_abs_rudder_deg"],
                   "paper_rms_cte_L": out["record"][0]["rms_cte_L"],
                   "paper_mean_abs_rudder_deg": out["record"][0]["mean_abs_rudder_deg"],
                   "ddpg_rms_cte_L": None if ddpg_val is None else ddpg_val["rms_cte_L"],
                   "wall_s": round(time.perf_counter() - t0, 1)},
    }
    out_file = args.out or str(REPO_ROOT / "training" / "configs" / (
        "pd_wheelover.yaml" if wheel_over else "pd_tuned.yaml"))
    Path(out_file).write_text(yaml.safe_dump(doc, sort_keys=False))
    print(json.dumps(doc["search"] | {"pd_ilos": best["config"]}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
