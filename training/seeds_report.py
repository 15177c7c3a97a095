"""Check the issue's targets for the selected policy of several training runs (e.g. 3 seeds).

    python -m training.seeds_report training/runs/ddpg_paper_s0 training/runs/ddpg_paper_s1 \
        training/runs/ddpg_paper_s2 [--json]

For each run folder: the run's summary (wall time, selected step), then ``evaluate.py``'s
figures for its ``policy_best`` against PD-ILOS (paper settings), and the targets:
success >= 98 % on 200 random single waypoints; the four quadrants reached; ellipse and eight
completed, calm and wind; RMS cross-track error of DDPG <= 0.92 x PD-ILOS on ellipse and eight
in calm and <= 0.925 x in wind.
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.seeds_report", file=sys.stderr)
    sys.exit(2)

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Optional

from training.evaluate import evaluate

LIMITS = {"calm": 0.92, "wind": 0.925}


def check(result: dict[str, Any]) -> dict[str, Any]:
    """Target name -> (value, passed)."""
    idx = {(c["path"], c["wind"], c["controller"]): c for c in result["cases"]}
    out: dict[str, Any] = {}
    sr = result["random_waypoints"]["success_rate"]
    out["success_rate_200"] = {"value": sr, "pass": sr >= 0.98}
    for q in range(1, 5):
        c = idx[(f"quadrant_{q}", "calm", "ddpg")]
        out[f"quadrant_{q}_reached"] = {"value": c["completed"], "pass": bool(c["completed"])}
    for path in ("ellipse", "eight"):
        for wind, limit in LIMITS.items():
            d, p = idx[(path, wind, "ddpg")], idx[(path, wind, "pd")]
            ratio = d["rms_cte_L"] / p["rms_cte_L"]
            out[f"{path}_{wind}"] = {
                "completed": d["completed"], "rms_ratio_vs_pd": round(ratio, 4),
                "ddpg_rms_cte_L": round(d["rms_cte_L"], 4),
                "pd_rms_cte_L": round(p["rms_cte_L"], 4),
                "ddpg_mean_abs_rudder_deg": round(d["mean_abs_rudder_deg"], 2),
                "pd_mean_abs_rudder_deg": round(p["mean_abs_rudder_deg"], 2),
                "pass": bool(d["completed"]) and ratio <= limit}
    out["all_pass"] = all(v["pass"] for v in out.values() if isinstance(v, dict))
    return out


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    report = []
    for run in args.runs:
        run = Path(run)
        summary = json.loads((run / "summary.json").read_text())
        res = evaluate(policy=str(run / "policy_best.json"), controllers=("pd", "ddpg"))
        report.append({"run": str(run), "seed": summary["seed"], "wall_s": summary["wall_s"],
                       "selected_step": (summary["best"] or {}).get("env_steps"),
                       "final_row_success": (summary["last_row"] or {}).get("success_rate100"),
                       "test_paths": res["test_paths"]["controllers"],
                       "targets": check(res)})
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for r in report:
            t = r["targets"]
            print(f"{r['run']}: seed {r['seed']}, {r['wall_s']:.0f} s, selected step "
                  f"{r['selected_step']}, all targets {'PASS' if t['all_pass'] else 'FAIL'}")
            for k, v in t.items():
                if isinstance(v, dict):
                    print(f"    {k}: {v}")
    return 0 if all(r["targets"]["all_pass"] for r in report) else 1


if __name__ == "__main__":
    sys.exit(main())
