"""Benchmark protocol v2 (``docs/benchmark/protocol.md``): the headline, its verdicts and tables.

Pure functions on the benchmark's rows (``training.benchmark.run_suite``: one per condition
and controller, with ``by_kind`` per category) and the decision costs
(``training.evaluation.decision_cost``):

* per category the mean RMS cross-track error [L] and mean |rudder| [deg]; over the
  categories the geometric mean of the controller's per-category RMS ratio to ``pd_tuned``;
* completion v2 (``kcs_guidance.metrics.completion_v2``) beside the 0.5 L count;
* the moonshot of a learned group and the NMPC target, with the margins by which each is
  met or missed, per condition.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from kcs_guidance.metrics import category_ratios, completion_v2, geometric_mean_ratio
from kcs_sim.model import X, Y

REPO_ROOT = Path(__file__).resolve().parents[2]
PROTOCOL_FILE = REPO_ROOT / "docs" / "benchmark" / "protocol.md"
REFERENCE = "pd_tuned"
#: the best classical controller of a condition is the better (geometric mean) of these
CLASSICAL = ("pd_tuned", "pd_wheelover")
NMPC = "nmpc"
#: sea states of the headline besides calm and the scenario wind
HEADLINE_SEA_STATES = ("bft6", "bft6_c10", "bft8", "bft8_c10", "calm_slow")
MIN_SEEDS = 3
MAX_CATEGORY_RATIO = 1.10        # no category more than 10 % worse than the best classical
MAX_NMPC_GM_RATIO = 1.25         # within 1.25x of the NMPC's geometric mean
MIN_COST_FACTOR = 100.0          # at least 100x cheaper per decision than the NMPC
NMPC_TARGET_RATIO = 0.5          # the NMPC: at most half of pd_tuned's RMS on ...
NMPC_TARGET_KINDS = ("sharp_corners", "u_turns")


def path_fields(scenario: Any, episode: Any) -> dict[str, Any]:
    """``run_paths`` hook: the v2 completion of one episode (counts only)."""
    s = episode.states_nd
    out = completion_v2(np.column_stack((s[:, X], s[:, Y])), scenario.waypoints_L,
                        scenario.start_xy_L)
    return {k: out[k] for k in ("completed_v2", "waypoints_passed_v2")}


def protocol_commit(path: Path = PROTOCOL_FILE, repo_root: Path = REPO_ROOT
                    ) -> dict[str, Any]:
    """The commit of the protocol file the run is under: ``git log -1 --format=%H -- FILE``,
    or ``"uncommitted"`` (with a warning) when the file differs from HEAD or is not in git."""
    rel = str(Path(path).relative_to(repo_root))

    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", "-C", str(repo_root), *args], capture_output=True,
                              text=True, check=False)
    try:
        sha = git("log", "-1", "--format=%H", "--", rel).stdout.strip()
        dirty = git("diff", "--quiet", "HEAD", "--", rel).returncode != 0
    except OSError as exc:
        return {"file": rel, "commit": "unknown", "warning": f"git not available ({exc})"}
    if not path.is_file():
        return {"file": rel, "commit": "uncommitted", "warning": f"{rel} does not exist"}
    if not sha or dirty:
        return {"file": rel, "commit": "uncommitted",
                "warning": f"{rel} differs from HEAD: this run is under no committed protocol"}
    return {"file": rel, "commit": sha}


def rms_by_kind(row: dict[str, Any]) -> dict[str, float]:
    """A benchmark row's mean RMS cross-track error [L] per path category (none: {})."""
    return {k: v["rms_cte_L"] for k, v in (row.get("by_kind") or {}).items()}


def add_ratios(rows: list[dict[str, Any]], reference: str = REFERENCE) -> None:
    """Per row, in place: ``v2`` = its per-category RMS ratios and geometric mean to the
    reference of the same condition (None where the condition has no reference row)."""
    refs = {r["condition"]: r for r in rows if r["controller"] == reference}
    for r in rows:
        ref = refs.get(r["condition"])
        if ref is None:
            r["v2"] = None
            continue
        r["v2"] = {"reference": reference,
                   "rms_ratio_by_kind": category_ratios(rms_by_kind(r), rms_by_kind(ref)),
                   "gm_rms_ratio": geometric_mean_ratio(rms_by_kind(r), rms_by_kind(ref))}


def best_classical(cond_rows: list[dict[str, Any]]) -> Optional[dict[str, Any]]:
    """The row of :data:`CLASSICAL` with the lowest geometric mean (ties: the first)."""
    rows = [r for name in CLASSICAL for r in cond_rows if r["controller"] == name
            and r.get("v2")]
    return min(rows, key=lambda r: r["v2"]["gm_rms_ratio"]) if rows else None


def seed_checks(row: dict[str, Any], best: dict[str, Any], nmpc: Optional[dict[str, Any]],
                cost: dict[str, dict[str, float]]) -> dict[str, Any]:
    """The moonshot's tests of one seed in one condition, each with its margin; a test that
    needs the NMPC is None when there is no NMPC row."""
    mine = rms_by_kind(row)
    cat = category_ratios(mine, rms_by_kind(best))
    out: dict[str, Any] = {
        "gm_vs_best": geometric_mean_ratio(mine, rms_by_kind(best)),
        "rudder_excess_deg": row["mean_abs_rudder_deg"] - best["mean_abs_rudder_deg"],
        "worst_category": max(cat, key=cat.get), "worst_category_ratio": max(cat.values()),
        "gm_vs_nmpc": None, "cost_factor": None}
    if nmpc is not None:
        out["gm_vs_nmpc"] = geometric_mean_ratio(mine, rms_by_kind(nmpc))
        mine_us = cost.get(row["controller"], {}).get("median_us")
        nmpc_us = cost.get(nmpc["controller"], {}).get("median_us")
        if mine_us and nmpc_us:
            out["cost_factor"] = nmpc_us / mine_us
    out["passed"] = bool(
        out["gm_vs_best"] < 1.0 and out["rudder_excess_deg"] <= 0.0
        and out["worst_category_ratio"] <= MAX_CATEGORY_RATIO
        and out["gm_vs_nmpc"] is not None and out["gm_vs_nmpc"] <= MAX_NMPC_GM_RATIO
        and out["cost_factor"] is not None and out["cost_factor"] >= MIN_COST_FACTOR)
    return out


def _worst(checks: list[dict[str, Any]]) -> dict[str, Any]:
    """The worst seed's figure of each test (the margin by which the group misses)."""
    def worst(key: str, fn=max):
        vals = [c[key] for c in checks if c[key] is not None]
        return fn(vals) if len(vals) == len(checks) and vals else None
    return {"gm_vs_best": worst("gm_vs_best"), "rudder_excess_deg": worst("rudder_excess_deg"),
            "worst_category_ratio": worst("worst_category_ratio"),
            "gm_vs_nmpc": worst("gm_vs_nmpc"), "cost_factor": worst("cost_factor", min),
            "seeds_passed": sum(c["passed"] for c in checks), "n_seeds": len(checks)}


def moonshot(rows: list[dict[str, Any]], cost: dict[str, dict[str, float]],
             required: Sequence[str]) -> dict[str, Any]:
    """The v2 moonshot per learned group (protocol, "What counts"), per condition the worst
    seed's figures; met only with >= MIN_SEEDS seeds all passing in every ``required``
    condition (and the run holding each of them and an NMPC row)."""
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    missing = [c for c in required if c not in conds]
    out: dict[str, Any] = {"required_conditions": list(required), "missing_conditions": missing,
                           "groups": {}}
    for group in dict.fromkeys(r["group"] for r in rows if r["kind"] == "learned"):
        per_cond = {}
        for c in conds:
            cr = [r for r in rows if r["condition"] == c]
            best = best_classical(cr)
            nmpc = next((r for r in cr if r["controller"] == NMPC), None)
            seeds = [r for r in cr if r["group"] == group]
            if best is None or not seeds:
                continue
            per_cond[c] = dict(best=best["controller"], nmpc=nmpc is not None,
                               **_worst([seed_checks(r, best, nmpc, cost) for r in seeds]))
        n = min((d["n_seeds"] for d in per_cond.values()), default=0)
        met = (not missing and n >= MIN_SEEDS and all(c in per_cond for c in required)
               and all(d["seeds_passed"] == d["n_seeds"] for d in per_cond.values()))
        out["groups"][group] = {"conditions": per_cond, "n_seeds": n, "moonshot": met}
    out["moonshot"] = any(g["moonshot"] for g in out["groups"].values())
    return out


def nmpc_target(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per condition with an NMPC row: its RMS ratio to pd_tuned on the sharp corners and the
    U-turns, its mean |rudder| against pd_tuned's, and whether the target is met."""
    out = {}
    for r in (r for r in rows if r["controller"] == NMPC and r.get("v2")):
        ref = next(x for x in rows if x["condition"] == r["condition"]
                   and x["controller"] == REFERENCE)
        ratios = {k: r["v2"]["rms_ratio_by_kind"][k] for k in NMPC_TARGET_KINDS}
        excess = r["mean_abs_rudder_deg"] - ref["mean_abs_rudder_deg"]
        out[r["condition"]] = {"rms_ratio": ratios, "rudder_excess_deg": excess,
                               "met": all(v <= NMPC_TARGET_RATIO for v in ratios.values())
                               and excess <= 0.0}
    return out


def verdicts(rows: list[dict[str, Any]], cost: dict[str, dict[str, float]],
             required: Sequence[str]) -> dict[str, Any]:
    """``add_ratios`` on the rows, then the moonshot and the NMPC target."""
    add_ratios(rows)
    return {"moonshot": moonshot(rows, cost, required), "nmpc_target": nmpc_target(rows)}


def _f(v: Optional[float], fmt: str) -> str:
    return "-" if v is None else fmt.format(v)


def _headline_row(r: dict[str, Any], kinds: Sequence[str], cost: dict[str, Any]) -> str:
    cells = [f"{r['by_kind'][k]['rms_cte_L']:.3f} / {r['by_kind'][k]['mean_abs_rudder_deg']:.1f}"
             for k in kinds]
    gm = r["v2"]["gm_rms_ratio"] if r.get("v2") else None
    n = r["n_paths"]
    return (f"| {r['controller']} | " + " | ".join(cells)
            + f" | {r['mean_abs_rudder_deg']:.2f} | {_f(gm, '{:.3f}')} | "
            f"{r.get('n_completed_v2', '-')}/{n} | {r['n_completed']}/{n} | "
            f"{_f(cost.get(r['controller'], {}).get('median_us'), '{:.0f}')} |")


def _group_row(rs: list[dict[str, Any]], kinds: Sequence[str]) -> str:
    cells = [f"{np.mean([r['by_kind'][k]['rms_cte_L'] for r in rs]):.3f} / "
             f"{np.mean([r['by_kind'][k]['mean_abs_rudder_deg'] for r in rs]):.1f}" for k in kinds]
    gms = [r["v2"]["gm_rms_ratio"] for r in rs if r.get("v2")]
    gm = f"{np.mean(gms):.3f} ± {np.std(gms):.3f}" if gms else "-"
    return (f"| **{rs[0]['group']}** (mean of {len(rs)} seeds) | " + " | ".join(cells)
            + f" | {np.mean([r['mean_abs_rudder_deg'] for r in rs]):.2f} | {gm} | "
            f"{np.mean([r.get('n_completed_v2', 0) for r in rs]):.1f} | "
            f"{np.mean([r['n_completed'] for r in rs]):.1f} | |")


def headline_markdown(result: dict[str, Any], kinds: Sequence[str]) -> list[str]:
    """The v2 headline: one table per condition (per category RMS [L] / mean |rudder| [deg],
    the suite's mean |rudder|, the geometric-mean ratio to pd_tuned, completion v2 and 0.5 L,
    the decision cost), learned groups also as their seed mean."""
    cost = result.get("decision_cost", {}).get("controllers", {})
    lines = []
    for c in (c["name"] for c in result["conditions"]):
        rows = [r for r in result["rows"] if r["condition"] == c]
        lines += [f"\n### v2 headline, {c}\n",
                  "| controller | " + " | ".join(f"{k} rms [L] / rudder [deg]" for k in kinds)
                  + " | mean abs rudder [deg] | gm rms ratio to pd_tuned | completed v2 | "
                  "completed 0.5 L | decision [us] |",
                  "|---|" + "---|" * (len(kinds) + 5)]
        lines += [_headline_row(r, kinds, cost) for r in rows]
        for g in dict.fromkeys(r["group"] for r in rows if r["kind"] == "learned"):
            rs = [r for r in rows if r["group"] == g]
            if len(rs) > 1:
                lines.append(_group_row(rs, kinds))
    return lines


def cost_markdown(cost: dict[str, Any]) -> list[str]:
    """The decision-cost table: median and 99th percentile [us] per controller."""
    lines = ["", "### cost of one decision", "", cost.get("how", ""), "",
             "| controller | median [us] | p99 [us] | calls |", "|---|---|---|---|"]
    for name, c in cost.get("controllers", {}).items():
        lines.append(f"| {name} | {c['median_us']:.1f} | {c['p99_us']:.1f} | {c['n_calls']} |")
    return lines


def _group_lines(group: str, g: dict[str, Any]) -> list[str]:
    lines = []
    for c, d in g["conditions"].items():
        lines.append(
            f"{group}, {c}: {d['seeds_passed']}/{d['n_seeds']} seeds pass against {d['best']}; "
            f"worst seed: gm ratio {_f(d['gm_vs_best'], '{:.3f}')} (< 1), rudder "
            f"{_f(d['rudder_excess_deg'], '{:+.2f}')} deg (<= 0), worst category ratio "
            f"{_f(d['worst_category_ratio'], '{:.3f}')} (<= {MAX_CATEGORY_RATIO}), gm vs NMPC "
            f"{_f(d['gm_vs_nmpc'], '{:.3f}')} (<= {MAX_NMPC_GM_RATIO}), NMPC cost / own "
            f"{_f(d['cost_factor'], '{:.0f}')}x (>= {MIN_COST_FACTOR:.0f}x)")
    note = "" if g["n_seeds"] >= MIN_SEEDS else f" (fewer than {MIN_SEEDS} seeds)"
    lines.append(f"{group}{note}: v2 moonshot " + ("MET" if g["moonshot"] else "not met"))
    return lines


def verdict_lines(v: dict[str, Any]) -> list[str]:
    """The v2 verdicts in words: per learned group and condition the worst seed's margins,
    the NMPC target per condition, a final line."""
    m = v["moonshot"]
    lines = []
    if m["missing_conditions"]:
        lines.append("this run lacks the protocol's conditions "
                     f"{', '.join(m['missing_conditions'])}: no moonshot can be declared")
    for group, g in m["groups"].items():
        lines += _group_lines(group, g)
    for c, t in v["nmpc_target"].items():
        r = t["rms_ratio"]
        lines.append(f"NMPC target, {c}: rms ratio to pd_tuned " + ", ".join(
            f"{k} {x:.3f}" for k, x in r.items()) + f" (<= {NMPC_TARGET_RATIO}), rudder "
            f"{t['rudder_excess_deg']:+.2f} deg (<= 0) -> " + ("met" if t["met"] else "not met"))
    if not v["nmpc_target"]:
        lines.append("NMPC target: no nmpc row in this run")
    lines.append("v2 moonshot (protocol.md, What counts): " + ("MET" if m["moonshot"]
                                                                else "NOT MET"))
    return lines
