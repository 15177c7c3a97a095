"""Robustness table: every controller on the ellipse, the eight and the held-out test paths in
every named sea state of ``kcs_sim/sea_states.yaml``.

In process (``kcs_guidance.runner.run_closed_loop`` with ``sea=``; the sea replaces the
scenario's wind; at slow revolutions the ship starts at their steady speed). Metrics of
``kcs_guidance.metrics`` over ground: RMS and maximum cross-track error [L], mean |rudder|
[deg], RMS rudder rate [deg/s], completion. The test paths are aggregated as
``training.evaluation.validation.run_paths`` does (mean RMS, max of max, completed count).

    python -m training.robustness [--controllers pd pd_tuned ddpg] [--sea-states NAME ...]
        [--test-paths 20] [--policy PATH] [--plot PNG] [--json]

prints the tables (ellipse, eight, test paths) and writes them to
``docs/results/robustness.json`` (``kcs_common.results``). ``python -m training.evaluate``
reports the same (its ``sea_states`` section; ``--sea-plot`` draws the PNG).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Dict, Optional, Sequence

import numpy as np

from kcs_common.results import command_line, publish
from kcs_guidance.paths import Scenario, load_scenario
from kcs_guidance.runner import run_closed_loop
from kcs_sim.sea import SeaState, load_sea_states

PATH_SCENARIOS = {"ellipse": "ellipse_calm", "eight": "eight_calm"}   # the path; sea replaced
ROW_KEYS = ("completed", "rms_cte_L", "max_cte_L", "mean_abs_rudder_deg", "rudder_rate_rms_deg_s")


def _clean(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _one(sc: Scenario, make: Callable[[], Any], sea: SeaState) -> Dict[str, Any]:
    res = run_closed_loop(sc, make(), sea=sea)
    row = {k: _clean(res.metrics.get(k)) for k in ROW_KEYS}
    row["termination"] = res.termination
    return row


def _paths(scenarios: Sequence[Scenario], make: Callable[[], Any], sea: SeaState
           ) -> Dict[str, Any]:
    rows = [_one(sc, make, sea) for sc in scenarios]

    def agg(key: str, f) -> Optional[float]:
        vals = [r[key] for r in rows if r[key] is not None]
        return float(f(vals)) if vals else None
    return {"n_paths": len(rows), "n_completed": int(sum(bool(r["completed"]) for r in rows)),
            "completed": all(bool(r["completed"]) for r in rows),
            "rms_cte_L": agg("rms_cte_L", np.mean), "max_cte_L": agg("max_cte_L", np.max),
            "mean_abs_rudder_deg": agg("mean_abs_rudder_deg", np.mean),
            "rudder_rate_rms_deg_s": agg("rudder_rate_rms_deg_s", np.mean)}


def robustness(factories: Dict[str, Callable[[], Any]], test_scenarios: Sequence[Scenario],
               sea_names: Optional[Sequence[str]] = None) -> Dict[str, Any]:
    """``{"sea_states": [...], "controllers": {ctrl: {sea: {ellipse, eight, test_paths}}}}``."""
    seas = load_sea_states()
    names = list(seas) if sea_names is None else list(sea_names)
    unknown = [n for n in names if n not in seas]
    if unknown:
        raise ValueError(f"unknown sea state(s) {unknown}; known: {', '.join(seas)}")
    paths = {k: load_scenario(v) for k, v in PATH_SCENARIOS.items()}
    table: Dict[str, Any] = {}
    for ctrl, make in factories.items():
        table[ctrl] = {}
        for name in names:
            entry = {k: _one(sc, make, seas[name]) for k, sc in paths.items()}
            if test_scenarios:
                entry["test_paths"] = _paths(test_scenarios, make, seas[name])
            table[ctrl][name] = entry
    return {"sea_states": names, "file": "kcs_sim/sea_states.yaml",
            "n_test_paths": len(test_scenarios), "controllers": table}


def plot(result: Dict[str, Any], out_png: Path) -> Path:
    """Cross-track error against sea state, one line per controller, one panel per path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = result["sea_states"]
    groups = [g for g in ("ellipse", "eight", "test_paths")
              if any(g in e for c in result["controllers"].values() for e in c.values())]
    fig, axes = plt.subplots(len(groups), 1, figsize=(11, 3.2 * len(groups)), sharex=True)
    axes = np.atleast_1d(axes)
    x = np.arange(len(names))
    for ax, g in zip(axes, groups):
        for ctrl, rows in result["controllers"].items():
            rms = [rows[n][g]["rms_cte_L"] for n in names]
            mx = [rows[n][g]["max_cte_L"] for n in names]
            line, = ax.plot(x, [np.nan if v is None else v for v in rms], "o-", label=ctrl)
            ax.plot(x, [np.nan if v is None else v for v in mx], "x:", color=line.get_color())
        ax.set_yscale("log")
        ax.set_ylabel(f"{g}\ncross-track [L]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(title="o RMS, x max", ncol=4, fontsize=8)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels(names, rotation=60, ha="right", fontsize=8)
    fig.suptitle("Path-following error against sea state (python -m training.evaluate)")
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def table_text(result: Dict[str, Any], group: str = "ellipse") -> str:
    """Markdown table: RMS / max cross-track error [L] per sea state (rows) and controller."""
    ctrls = list(result["controllers"])
    lines = ["| sea state | " + " | ".join(f"{c}: RMS / max [L], mean abs rudder [deg], done"
                                          for c in ctrls) + " |",
             "|---|" + "---|" * len(ctrls)]
    for n in result["sea_states"]:
        cells = []
        for c in ctrls:
            r = result["controllers"][c][n][group]
            done = (f"{r['n_completed']}/{r['n_paths']}" if "n_paths" in r
                    else ("yes" if r["completed"] else "no"))
            f = (lambda v: "-" if v is None else f"{v:.3f}")
            g = (lambda v: "-" if v is None else f"{v:.1f}")
            cells.append(f"{f(r['rms_cte_L'])} / {f(r['max_cte_L'])}, "
                         f"{g(r['mean_abs_rudder_deg'])}, {done}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def held_out_paths(n: int) -> list:
    """The held-out test paths of ``training.evaluate`` (``TEST_PATHS_SEED``), ``n`` of them."""
    from training.config import ValidationConfig
    from training.evaluate import TEST_PATHS_SEED
    from training.evaluation.validation import random_paths
    if n <= 0:
        return []
    v = ValidationConfig()
    return random_paths(TEST_PATHS_SEED, n, v.n_waypoints, v.segment_min_L, v.segment_max_L,
                        v.max_turn_deg, prefix="test")


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: the robustness tables, printed and written to docs/results/robustness.json."""
    ap = argparse.ArgumentParser(prog="python -m training.robustness",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--controllers", nargs="+", default=["pd", "pd_tuned", "ddpg"])
    ap.add_argument("--sea-states", nargs="+", default=None,
                    help="sea states of kcs_sim/sea_states.yaml (default all)")
    ap.add_argument("--test-paths", type=int, default=20, help="held-out paths (0: none)")
    ap.add_argument("--policy", default=None, help="DDPG policy .json (default shipped)")
    ap.add_argument("--plot", default=None, help="PNG of the error against sea state")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    import torch
    from training.evaluate import make_factories
    torch.set_num_threads(1)
    try:
        factories = make_factories(args.policy, None, list(args.controllers))
        result = robustness(factories, held_out_paths(args.test_paths), args.sea_states)
    except (ValueError, OSError) as exc:
        print(f"robustness: {exc}", file=sys.stderr)
        return 2
    publish("robustness", result, command_line("training.robustness", argv))
    if args.plot:
        plot(result, Path(args.plot))
    groups = ["ellipse", "eight"] + (["test_paths"] if result["n_test_paths"] else [])
    print(json.dumps(result, indent=1) if args.json else "\n\n".join(
        f"{g}:\n{table_text(result, g)}" for g in groups))
    return 0


if __name__ == "__main__":
    sys.exit(main())
