"""The honest benchmark: every controller on the held-out path suite, calm, in wind and seas.

    python -m training.benchmark [--out-dir docs/benchmark] [--frontier FILE]
        [--controllers NAME...] [--conditions NAME... | --sea-states NAME... | none | all]
        [--learned NAME=POLICY.json[,POLICY.json...] ...] [--no-discover] [--cost-only]

The rules are those of ``docs/benchmark/protocol.md`` (protocol v2, fixed before the new
controllers were run); the run prints the commit of that file and writes it into the JSON
(``uncommitted``, with a warning, when the file differs from HEAD).

Suite: :mod:`training.evaluation.heldout` (sharp corners, U-turns, long gentle curves, random
multi-waypoint paths, the paper's ellipse and eight; 24 paths from seeds disjoint from
training, validation/selection and PD tuning). Conditions (``--conditions``, default
``headline``): calm, the scenario wind (``ellipse_wind.yaml``: 15 m/s from 090 deg, the paper's
wind model) and the named sea states of ``kcs_sim/sea_states.yaml`` (the headline: Beaufort 6
and 8 with and without a 1 m/s current, the slow propeller; ``all``: every sea state).
``--sea-states`` (the older option): calm, the scenario wind and the named sea states.

Controllers (``--controllers``, by name, :data:`CONTROLLERS`): ``pd`` (paper), ``pd_tuned``
(training/configs/pd_tuned.yaml), any controller of ``training.evaluate.make_factories``
(``pd_wheelover``, ``nmpc``), the PD-ILOS frontier (``pd_frontier``, ``--frontier``, written by
``python -m training.tune_pd --frontier-budgets-deg``), ``ddpg`` (the shipped policy), and
learned groups of several seeds (``learned``: every group :func:`discover_runs` finds, by
``<name>_s<k>``, and those of ``--learned``; or one group by name).

Protocol v2 (:mod:`training.evaluation.protocol_v2`): per condition and category the mean RMS
cross-track error [L] and mean |rudder| [deg], the geometric mean over the categories of the
RMS ratio to ``pd_tuned``, completion v2 (feasible-turn pass distances) beside the 0.5 L
count, the cost of one decision [us] (:mod:`training.evaluation.decision_cost`), the moonshot
and the NMPC target with their margins. Protocol v1, unchanged, after it: per controller and
condition the suite means of the RMS cross-track error [L], of the mean |rudder| [deg] and of
the RMS rudder rate [deg/s], the paths completed (0.5 L), the mean RMS error per kind; per
learned group mean, standard deviation (ddof 0), min and max over its seeds; its verdict: a
learned group whose every seed (3 or more) has a lower mean RMS error than ``pd_tuned`` at no
more mean |rudder| and completes at least as many paths, in every condition; and, per seed,
whether any PD-ILOS point (paper, tuned, frontier) dominates it. Writes ``benchmark.json``,
``benchmark.md``, ``pareto.png`` (RMS error against mean |rudder|, the PD frontier as a line;
calm and wind) and ``sea_states.png`` to ``--out-dir``. ``ddpg`` (the shipped policy) is one of
the ``ddpg_paper`` seeds (s0's selected snapshot).
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.benchmark",
          file=sys.stderr)
    sys.exit(2)

import argparse
import dataclasses
import json
import math
import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np
import torch
import yaml

from kcs_common.results import command_line, publish
from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.policy import PolicyLoadError
from kcs_guidance.controllers import PDILOSConfig, PDILOSController
from kcs_guidance.metrics import category_means
from kcs_guidance.paths import Scenario, load_scenario
from kcs_sim.sea import load_sea_states, sea_state
from training.evaluation.headline import headline
from training.evaluation import protocol_v2 as v2
from training.evaluation.decision_cost import HOW as COST_HOW
from training.evaluation.decision_cost import cost_table
from training.evaluation.heldout import HELDOUT_SEEDS, KINDS, check_heldout, heldout_suite
from training.evaluation.validation import run_paths

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO_ROOT / "docs" / "benchmark"
DEFAULT_FRONTIER = REPO_ROOT / "training" / "configs" / "pd_frontier.yaml"
DEFAULT_PD_TUNED = REPO_ROOT / "training" / "configs" / "pd_tuned.yaml"
#: the shipped selected policies of the learned groups, ``<name>_s<k>.json`` (training/ship_policy.py)
GROUPS_DIR = REPO_ROOT / "ros2_ws" / "src" / "kcs_drl_agent" / "models" / "groups"
SUMMARY_KEYS = ("n_completed", "rms_cte_L", "max_cte_L", "mean_abs_rudder_deg",
                "rudder_rate_rms_deg_s")
MIN_SEEDS = 3


def _scenario_wind() -> dict[str, Any]:
    sc = load_scenario("ellipse_wind")
    return {"name": f"wind_{sc.wind_speed_mps:g}mps_from{sc.wind_from_deg:03.0f}",
            "wind_speed_mps": sc.wind_speed_mps, "wind_from_deg": sc.wind_from_deg,
            "source": "kcs_guidance scenario ellipse_wind.yaml (paper wind model)"}


#: the conditions before the sea states: calm and the scenario wind (paper wind model)
CONDITIONS: tuple[Callable[[], dict[str, Any]], ...] = (
    lambda: {"name": "calm", "wind_speed_mps": 0.0, "wind_from_deg": 0.0, "source": "calm"},
    _scenario_wind)


def headline_condition_names() -> list[str]:
    """The protocol's conditions: calm, the scenario wind, ``protocol_v2.HEADLINE_SEA_STATES``."""
    return [f()["name"] for f in CONDITIONS] + list(v2.HEADLINE_SEA_STATES)


def conditions_from(names: Sequence[str]) -> list[dict[str, Any]]:
    """``--conditions``: ``calm``, ``wind`` (the scenario wind), sea-state names, ``headline``
    (the protocol's set) or ``all`` (calm, wind, every sea state), in order, each once;
    an unknown name raises ValueError listing the known ones."""
    base = {"calm": CONDITIONS[0], "wind": CONDITIONS[1]}
    seas = [n for n in load_sea_states() if n != "calm"]
    expand = {"headline": ["calm", "wind", *v2.HEADLINE_SEA_STATES],
              "all": ["calm", "wind", *seas]}
    wanted = list(dict.fromkeys(n for name in names for n in expand.get(name, [name])))
    unknown = [n for n in wanted if n not in base and n not in seas]
    if unknown:
        raise ValueError(f"--conditions: unknown {unknown}; known: headline, all, calm, wind, "
                         + ", ".join(seas))
    return [base[n]() if n in base else sea_conditions([n])[0] for n in wanted]


def sea_conditions(names: Optional[Sequence[str]] = None) -> list[dict[str, Any]]:
    """Conditions of the named sea states (default: every one but ``calm``, a condition
    already); an unknown name raises ValueError listing the known ones."""
    seas = load_sea_states()
    names = [n for n in seas if n != "calm"] if names is None else list(names)
    unknown = [n for n in names if n not in seas]
    if unknown:
        raise ValueError(f"--sea-states: unknown {unknown}; known: {', '.join(seas)}")
    return [{"name": n, "wind_speed_mps": 0.0, "wind_from_deg": 0.0, "sea_state": n,
             "source": "kcs_sim/sea_states.yaml"} for n in names]


@dataclass
class Entry:
    """One controller of the benchmark: ``group`` collects the seeds of a learned variant."""

    label: str
    group: str
    kind: str                   # "pd", "pd_frontier" or "learned"
    factory: Callable[[], Any]
    seed: Optional[int] = None
    source: str = ""


def in_condition(sc: Scenario, cond: dict[str, Any]) -> Scenario:
    """The scenario with the condition's wind (speed m/s, direction FROM deg) or sea state."""
    sea = sea_state(cond["sea_state"]) if cond.get("sea_state") else None
    return dataclasses.replace(sc, wind_speed_mps=float(cond["wind_speed_mps"]),
                               wind_from_deg=float(cond["wind_from_deg"]), sea=sea)


def _pd_entry(label: str, group: str, kind: str, cfg: PDILOSConfig, source: str) -> Entry:
    def make():
        c = PDILOSController(cfg)
        c.name = label
        return c
    return Entry(label, group, kind, make, source=source)


def policy_entry(label: str, group: str, path: str | Path) -> Entry:
    """A learned controller from a policy file (``DDPGController.from_file``)."""
    proto = DDPGController.from_file(path)
    seed = proto.metadata.get("training", {}).get("seed", proto.metadata.get(
        "config", {}).get("seed"))

    def make():
        c = DDPGController(proto.actor, proto.spec, proto.metadata)
        c.name = label
        return c
    return Entry(label, group, "learned", make, seed=seed, source=str(path))


def discover_runs(groups_dir: Path = GROUPS_DIR) -> dict[str, list[Path]]:
    """``<name>_s<k>.json`` under ``groups_dir``, grouped by name, seeds sorted."""
    groups: dict[str, list[tuple[int, Path]]] = {}
    for p in sorted(groups_dir.glob("*_s*.json")):
        m = re.fullmatch(r"(.+)_s(\d+)", p.stem)
        if m:
            groups.setdefault(m.group(1), []).append((int(m.group(2)), p))
    return {g: [p for _, p in sorted(v)] for g, v in groups.items()}


def load_frontier(path: Path) -> list[dict[str, Any]]:
    """Frontier points of ``tune_pd --frontier-budgets-deg``, one per distinct trial."""
    try:
        doc = yaml.safe_load(Path(path).read_text())
        points = doc["frontier"]
        seen, out = set(), []
        for p in points:
            if p["trial"] not in seen:
                seen.add(p["trial"])
                out.append(dict(p, config=PDILOSConfig(**p["pd_ilos"])))
        return out
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: cannot read the PD-ILOS frontier ({exc}); run python -m "
                         "training.tune_pd --frontier-budgets-deg 4.5 4.75 5.5 6 8") from exc


def _frontier_entries(frontier_file: Optional[Path]) -> list[Entry]:
    if frontier_file is None:
        return []
    return [_pd_entry(f"pd_frontier_b{p['budget_deg']:g}", "pd_frontier", "pd_frontier",
                      p["config"], f"{frontier_file} trial {p['trial']}")
            for p in load_frontier(frontier_file)]


def _pd_tuned_entries(_frontier: Optional[Path]) -> list[Entry]:
    from training.evaluate import load_pd_tuned
    return [_pd_entry("pd_tuned", "pd_tuned", "pd", load_pd_tuned(DEFAULT_PD_TUNED),
                      str(DEFAULT_PD_TUNED))]


#: The controller registry: name -> builder of its entries (given the frontier file). A name
#: not here is looked up in ``training.evaluate.make_factories`` (see ``_evaluate_entry``), so a
#: controller added there (``pd_wheelover``, ``nmpc``) is a benchmark controller too.
CONTROLLERS: dict[str, Callable[[Optional[Path]], list[Entry]]] = {
    "pd": lambda _f: [_pd_entry("pd", "pd", "pd", PDILOSConfig(), "PDILOSConfig() (paper)")],
    "pd_tuned": _pd_tuned_entries,
    "pd_frontier": _frontier_entries,
    "ddpg": lambda _f: [policy_entry("ddpg", "ddpg", DDPGController.from_file().source)],
}
#: the default set, in table order; "learned" = every learned group (discovered, --learned)
DEFAULT_CONTROLLERS = ("pd", "pd_tuned", "pd_wheelover", "nmpc", "pd_frontier", "ddpg",
                       "learned")
#: default members that may not exist yet: skipped with a note when nothing provides them
OPTIONAL_CONTROLLERS = ("pd_wheelover", "nmpc")
PD_KINDS = ("pd", "pd_frontier")


def _evaluate_entry(name: str) -> Optional[Entry]:
    """A controller of ``training.evaluate.make_factories`` by name (None if it has none);
    kind ``pd`` for a PD-ILOS variant (``pd_*``), else ``classical``."""
    from training.evaluate import make_factories
    make = make_factories(None, None, [name]).get(name)
    if make is None:
        return None

    def named():
        c = make()
        c.name = name
        return c
    return Entry(name, name, "pd" if name.startswith("pd") else "classical", named,
                 source="training.evaluate.make_factories")


def _group_entries(group: str, paths: Sequence[Path]) -> list[Entry]:
    out = []
    for i, p in enumerate(paths):
        e = policy_entry(f"{group}#{i}", group, p)
        e.label = f"{group}_s{e.seed}" if e.seed is not None else e.label
        out.append(e)
    return out


def _entries_of(name: str, frontier_file: Optional[Path], groups: dict[str, list[Path]],
                default: bool) -> list[Entry]:
    if name in CONTROLLERS:
        return CONTROLLERS[name](frontier_file)
    if name == "learned":
        return [e for g, paths in groups.items() for e in _group_entries(g, paths)]
    if name in groups:
        return _group_entries(name, groups[name])
    e = _evaluate_entry(name)
    if e is not None:
        return [e]
    if default and name in OPTIONAL_CONTROLLERS:
        print(f"benchmark: no controller {name!r} yet (training.evaluate.make_factories has "
              "none): left out", file=sys.stderr)
        return []
    raise ValueError(f"--controllers: unknown {name!r}; known: "
                     f"{', '.join([*CONTROLLERS, *OPTIONAL_CONTROLLERS, 'learned', *groups])}")


def build_entries(frontier_file: Optional[Path], learned: dict[str, list[str]],
                  discover: bool, names: Optional[Sequence[str]] = None) -> list[Entry]:
    """The entries of ``names`` (default :data:`DEFAULT_CONTROLLERS`), in that order: registry
    names, ``learned`` (every group), a learned group's name, or a ``make_factories`` name;
    an unknown name raises ValueError listing the known ones. A label appears once."""
    groups = discover_runs() if discover else {}
    groups.update({k: [Path(p) for p in v] for k, v in learned.items()})
    out: list[Entry] = []
    for name in (DEFAULT_CONTROLLERS if names is None else names):
        out += [e for e in _entries_of(name, frontier_file, groups, names is None)
                if e.label not in {x.label for x in out}]
    return out


def summarize(res: dict[str, Any], kinds: Sequence[str]) -> dict[str, Any]:
    """Suite means from ``run_paths`` plus the mean RMS error and |rudder| per kind."""
    row = {k: res[k] for k in SUMMARY_KEYS}
    row["n_paths"] = len(res["paths"])
    row["n_completed_v2"] = int(sum(bool(r.get("completed_v2")) for r in res["paths"]))
    by_kind = category_means(res["paths"], kinds, ("rms_cte_L", "mean_abs_rudder_deg"),
                             ("completed", "completed_v2"))
    for v in by_kind.values():
        v["n_completed"], v["n_completed_v2"] = v.pop("completed"), v.pop("completed_v2")
    row["by_kind"] = by_kind
    return row


def _condition_rows(job: tuple) -> list[dict[str, Any]]:
    """Worker: the rows of one condition, its entries built anew from ``build_entries``'s
    arguments (a factory is a closure: it does not pickle)."""
    entry_args, cond, suite = job
    return run_suite(build_entries(*entry_args), [cond], suite)


def run_suite_in_processes(entry_args: tuple, conditions: list[dict[str, Any]],
                           suite: list[tuple[str, Scenario]], jobs: int
                           ) -> list[dict[str, Any]]:
    """:func:`run_suite` of ``build_entries(*entry_args)`` with the conditions shared out over
    ``jobs`` fresh (spawned, one-thread) processes: the same rows in the same order. Spawned,
    not forked: a fork of a process with threads (DDS, a test runner) can hang."""
    import multiprocessing
    work = [(entry_args, cond, suite) for cond in conditions]
    with multiprocessing.get_context("spawn").Pool(min(jobs, len(work))) as pool:
        parts = pool.map(_condition_rows, work, chunksize=1)
    return [row for part in parts for row in part]


def run_suite(entries: list[Entry], conditions: list[dict[str, Any]],
              suite: list[tuple[str, Scenario]]) -> list[dict[str, Any]]:
    """One row per condition and controller (suite means, see :func:`summarize`; ``wall_s``:
    the seconds its paths took)."""
    kinds = [k for k, _ in suite]
    rows = []
    for cond in conditions:
        scen = [in_condition(sc, cond) for _, sc in suite]
        for e in entries:
            t0 = time.perf_counter()
            res = run_paths(e.factory, scen, per_path=v2.path_fields)
            rows.append({"condition": cond["name"], "controller": e.label, "group": e.group,
                         "kind": e.kind, "seed": e.seed, **summarize(res, kinds),
                         "wall_s": round(time.perf_counter() - t0, 2)})
    return rows


def _stats(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    return {"mean": float(a.mean()), "std": float(a.std()), "min": float(a.min()),
            "max": float(a.max())}


def group_stats(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per learned group and condition: mean/std/min/max over seeds of the suite means."""
    out = []
    keys = dict.fromkeys((r["condition"], r["group"]) for r in rows if r["kind"] == "learned")
    for cond, group in keys:
        rs = [r for r in rows if r["condition"] == cond and r["group"] == group]
        out.append({"condition": cond, "group": group, "n_seeds": len(rs),
                    "seeds": [r["seed"] for r in rs],
                    **{k: _stats([r[k] for r in rs]) for k in
                       ("rms_cte_L", "mean_abs_rudder_deg", "rudder_rate_rms_deg_s",
                        "n_completed")}})
    return out


def dominated_by_pd(row: dict[str, Any], pd_rows: list[dict[str, Any]]) -> bool:
    """True when some PD-ILOS (paper, tuned or frontier) row has no more mean |rudder| and no
    more RMS error than ``row`` (same condition)."""
    return any(p["mean_abs_rudder_deg"] <= row["mean_abs_rudder_deg"]
               and p["rms_cte_L"] <= row["rms_cte_L"] for p in pd_rows)


def pd_frontier_points(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The non-dominated PD-ILOS rows of one condition, by increasing mean |rudder|."""
    out: list[dict[str, Any]] = []
    for r in sorted((r for r in rows if r["kind"] in PD_KINDS),
                    key=lambda r: (r["mean_abs_rudder_deg"], r["rms_cte_L"])):
        if not out or r["rms_cte_L"] < out[-1]["rms_cte_L"]:
            out.append(r)
    return out


def beats(row: dict[str, Any], ref: dict[str, Any]) -> bool:
    """Lower mean RMS error at no more mean |rudder|, completing at least as many paths."""
    return (row["rms_cte_L"] < ref["rms_cte_L"]
            and row["mean_abs_rudder_deg"] <= ref["mean_abs_rudder_deg"]
            and row["n_completed"] >= ref["n_completed"])


def verdict(rows: list[dict[str, Any]], reference: str = "pd_tuned") -> dict[str, Any]:
    """The moonshot test per learned group (see the module doc) and its frontier check."""
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    out: dict[str, Any] = {"reference": reference, "min_seeds": MIN_SEEDS, "groups": {}}
    for group in dict.fromkeys(r["group"] for r in rows if r["kind"] == "learned"):
        per_cond = {}
        for cond in conds:
            ref = next(r for r in rows if r["condition"] == cond and r["controller"] == reference)
            pds = [r for r in rows if r["condition"] == cond and r["kind"] in PD_KINDS]
            seeds = [r for r in rows if r["condition"] == cond and r["group"] == group]
            per_cond[cond] = {
                "seeds_beating_reference": sum(beats(r, ref) for r in seeds),
                "seeds_not_dominated_by_pd": sum(not dominated_by_pd(r, pds) for r in seeds),
                "n_seeds": len(seeds)}
        n = min(c["n_seeds"] for c in per_cond.values())
        passed = n >= MIN_SEEDS and all(c["seeds_beating_reference"] == c["n_seeds"]
                                        for c in per_cond.values())
        out["groups"][group] = {"conditions": per_cond, "n_seeds": n, "moonshot": passed}
    out["moonshot"] = any(g["moonshot"] for g in out["groups"].values())
    return out


def verdict_lines(v: dict[str, Any]) -> list[str]:
    """The verdict in words, one line per learned group and a final line; conditions are
    named only where some seed beats the reference."""
    lines = []
    for group, g in v["groups"].items():
        conds = g["conditions"]
        won = [c for c, d in conds.items() if d["seeds_beating_reference"] == d["n_seeds"]]
        some = [f"{c} {d['seeds_beating_reference']}/{d['n_seeds']}" for c, d in conds.items()
                if 0 < d["seeds_beating_reference"]]
        off = sum(d["seeds_not_dominated_by_pd"] > 0 for d in conds.values())
        note = "" if g["n_seeds"] >= v["min_seeds"] else f" (fewer than {v['min_seeds']} seeds)"
        lines.append(
            f"{group}{note}: every seed beats {v['reference']} at no more rudder in "
            f"{len(won)} of {len(conds)} conditions; seeds beating it: "
            + (", ".join(some) if some else "none, in any condition")
            + f"; a seed off the PD frontier in {off} of {len(conds)} conditions"
            + (" -> MOONSHOT MET" if g["moonshot"] else " -> not met"))
    lines.append("moonshot (a learned group below tuned PD-ILOS at no more rudder, in calm and "
                 f"each condition, {v['min_seeds']}/{v['min_seeds']} seeds or more): "
                 + ("MET" if v["moonshot"] else "NOT MET"))
    return lines


def _fmt_stat(s: dict[str, float], fmt: str) -> str:
    return f"{fmt.format(s['mean'])} ± {fmt.format(s['std'])}"


def _kinds(result: dict[str, Any]) -> list[str]:
    """The suite's categories in the order of ``KINDS`` (all of them for the held-out suite)."""
    present = {p["kind"] for p in result["suite"]}
    return [k for k in KINDS if k in present]


def markdown(result: dict[str, Any]) -> str:
    """Protocol v2 (its commit, the headline per condition, the verdicts, the decision costs),
    then the tables and the verdict of protocol v1, unchanged (:func:`markdown_v1`)."""
    lines = []
    if "v2" in result:
        p = result["v2"]["protocol"]
        lines += [f"Protocol v2: `{p['file']}` at commit {p['commit']}"
                  + (f" (WARNING: {p['warning']})" if p.get("warning") else "") + "."]
        lines += v2.headline_markdown(result, _kinds(result))
        lines += ["", "v2 verdicts:", ""] + [f"- {s}" for s in v2.verdict_lines(result["v2"])]
    if result.get("decision_cost"):
        lines += v2.cost_markdown(result["decision_cost"])
    lines += ["", "## Protocol v1 tables and verdict (unchanged)", ""]
    return "\n".join(lines).lstrip("\n") + "\n" + markdown_v1(result)


def markdown_v1(result: dict[str, Any]) -> str:
    """The benchmark tables (one per condition), the seed groups and the verdict."""
    lines = []
    for cond in (c for c in result["conditions"] if not c.get("sea_state")):
        c = cond["name"]
        lines += [f"\n### {c}\n", "| controller | seed | completed | rms cte [L] | mean abs "
                  "rudder [deg] | rudder rate rms [deg/s] | " +
                  " | ".join(f"{k} rms [L]" for k in _kinds(result)) + " |",
                  "|---|---|---|---|---|---|" + "---|" * len(_kinds(result))]
        for r in (r for r in result["rows"] if r["condition"] == c):
            lines.append(
                f"| {r['controller']} | {'-' if r['seed'] is None else r['seed']} | "
                f"{r['n_completed']}/{r['n_paths']} | {r['rms_cte_L']:.3f} | "
                f"{r['mean_abs_rudder_deg']:.2f} | {r['rudder_rate_rms_deg_s']:.3f} | "
                + " | ".join(f"{r['by_kind'][k]['rms_cte_L']:.3f}" for k in _kinds(result))
                + " |")
        groups = [g for g in result["groups"] if g["condition"] == c]
        if groups:
            lines += ["", "| learned group | seeds | rms cte [L] mean ± std (min-max) | mean abs "
                      "rudder [deg] mean ± std | completed mean |", "|---|---|---|---|---|"]
            for g in groups:
                rms = g["rms_cte_L"]
                lines.append(f"| {g['group']} | {g['n_seeds']} | {_fmt_stat(rms, '{:.3f}')} "
                             f"({rms['min']:.3f}-{rms['max']:.3f}) | "
                             f"{_fmt_stat(g['mean_abs_rudder_deg'], '{:.2f}')} | "
                             f"{g['n_completed']['mean']:.1f} |")
    lines += sea_markdown(result)
    lines += ["", "Verdict:", ""] + [f"- {s}" for s in verdict_lines(result["verdict"])]
    return "\n".join(lines).lstrip("\n") + "\n"


def _sea_points(result: dict[str, Any]) -> dict[str, dict[str, tuple]]:
    """{controller or learned group: {sea state: (rms mean, rms std, rudder mean, completed
    mean)}} for the PD-ILOS rows and the learned groups' seed statistics."""
    out: dict[str, dict[str, tuple]] = {}
    for r in result["rows"]:
        if r["kind"] in ("pd", "classical"):
            out.setdefault(r["controller"], {})[r["condition"]] = (
                r["rms_cte_L"], 0.0, r["mean_abs_rudder_deg"], float(r["n_completed"]))
    for g in result["groups"]:
        out.setdefault(g["group"], {})[g["condition"]] = (
            g["rms_cte_L"]["mean"], g["rms_cte_L"]["std"], g["mean_abs_rudder_deg"]["mean"],
            g["n_completed"]["mean"])
    return out


def sea_markdown(result: dict[str, Any]) -> list[str]:
    """One table over the sea states: per PD-ILOS controller and learned group (seed mean),
    the mean RMS cross-track error [L] / mean |rudder| [deg] / paths completed."""
    seas = result.get("sea_states") or []
    if not isinstance(seas, list) or not seas:
        return []
    pts = _sea_points(result)
    lines = ["", "### sea states (kcs_sim/sea_states.yaml)", "",
             "Each cell: RMS cte [L] / mean abs rudder [deg] / paths completed (of "
             f"{len(result['suite'])}); learned groups: the mean over their seeds.", "",
             "| sea state | " + " | ".join(pts) + " |", "|---|" + "---|" * len(pts)]
    for sea in seas:
        cells = []
        for by_sea in pts.values():
            v = by_sea.get(sea)
            cells.append("-" if v is None else f"{v[0]:.3f} / {v[2]:.1f} / {v[3]:.1f}")
        lines.append(f"| {sea} | " + " | ".join(cells) + " |")
    return lines


def pareto_plot(result: dict[str, Any], path: Path) -> None:
    """RMS cte against mean |rudder| per condition: PD points, PD frontier line, learned
    seeds (small markers) and group means with their seed spread (error bars)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conds = [c["name"] for c in result["conditions"] if not c.get("sea_state")]
    fig, axes = plt.subplots(1, len(conds), figsize=(6.5 * len(conds), 5.2), squeeze=False)
    for ax, c in zip(axes[0], conds):
        rows = [r for r in result["rows"] if r["condition"] == c]
        fr = pd_frontier_points(rows)
        ax.step([r["mean_abs_rudder_deg"] for r in fr], [r["rms_cte_L"] for r in fr], "-",
                where="post", color="0.5", lw=1.2,
                label="PD-ILOS frontier (non-dominated PD points)")
        for r in (r for r in rows if r["kind"] != "learned"):
            tuned = r["group"] == "pd_frontier"
            ax.plot(r["mean_abs_rudder_deg"], r["rms_cte_L"], "o" if tuned else "s",
                    color="0.45" if tuned else "k", ms=5 if tuned else 6)
            ax.annotate(r["controller"].replace("pd_frontier_b", "b=") if tuned else
                        r["controller"], (r["mean_abs_rudder_deg"], r["rms_cte_L"]),
                        textcoords="offset points", xytext=(5, 4), fontsize=7)
        for i, g in enumerate(x for x in result["groups"] if x["condition"] == c):
            col = f"C{i}"
            seeds = [r for r in rows if r["group"] == g["group"]]
            ax.plot([r["mean_abs_rudder_deg"] for r in seeds], [r["rms_cte_L"] for r in seeds],
                    ".", color=col, alpha=0.6)
            ax.errorbar(g["mean_abs_rudder_deg"]["mean"], g["rms_cte_L"]["mean"],
                        xerr=g["mean_abs_rudder_deg"]["std"], yerr=g["rms_cte_L"]["std"],
                        fmt="D", color=col, capsize=3,
                        label=f"{g['group']} ({g['n_seeds']} seed{'s' * (g['n_seeds'] > 1)})")
        ax.set_xlabel("mean |rudder| [deg] (held-out suite mean)")
        ax.set_ylabel("RMS cross-track error [L] (held-out suite mean)")
        ax.set_title(f"held-out suite, {c}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: matplotlib's cycle without its grey (C7), which is the paper PD's colour here
_LEARNED_COLOURS = tuple(f"C{i}" for i in range(10) if i != 7)


def sea_plot(result: dict[str, Any], path: Path) -> bool:
    """RMS cte and mean |rudder| against sea state: PD-ILOS controllers as lines, learned
    groups as their seed mean with the seed spread; False when there is no sea state."""
    seas = result.get("sea_states") or []
    if not isinstance(seas, list) or not seas:
        return False
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_e, ax_r) = plt.subplots(2, 1, figsize=(max(9.0, 0.55 * len(seas)), 8.0),
                                     sharex=True)
    x = np.arange(len(seas))
    for i, (name, by_sea) in enumerate(_sea_points(result).items()):
        pts = [by_sea.get(s, (np.nan,) * 4) for s in seas]
        style = dict(color="k" if name == "pd_tuned" else ("0.55" if name.startswith("pd")
                                                            else _LEARNED_COLOURS[i % 9]),
                     lw=2.0 if name == "pd_tuned" else 1.0)
        ax_e.errorbar(x, [p[0] for p in pts], yerr=[p[1] for p in pts], fmt="o-", ms=3,
                      capsize=2, label=name, **style)
        ax_r.plot(x, [p[2] for p in pts], "o-", ms=3, **style)
    ax_e.set_yscale("log")
    ax_e.set_ylabel("RMS cross-track error [L]\n(held-out suite mean)")
    ax_r.set_ylabel("mean |rudder| [deg]")
    ax_r.set_xticks(x, seas, rotation=60, ha="right", fontsize=8)
    ax_e.set_title("held-out suite across the sea states of kcs_sim/sea_states.yaml")
    for ax in (ax_e, ax_r):
        ax.grid(alpha=0.3)
    ax_e.legend(fontsize=7, ncol=3, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def benchmark(entries: list[Entry], suite: Optional[list[tuple[str, Scenario]]] = None,
              sea: Optional[list[dict[str, Any]]] = None,
              conditions: Optional[list[dict[str, Any]]] = None,
              cost_repeats: int = 3, jobs: int = 1,
              entry_args: Optional[tuple] = None) -> dict[str, Any]:
    """The benchmark result dict (``benchmark.json``); ``sea``: the sea-state conditions
    (:func:`sea_conditions`; default none) after calm and the scenario wind, or
    ``conditions`` (:func:`conditions_from`) instead of all three. Both protocols' tables and
    verdicts, the decision costs (measured in this process, before the suite) and the commit
    of the protocol file. ``jobs`` > 1 with ``entry_args`` (the arguments that built
    ``entries``): the suite in that many processes (:func:`run_suite_in_processes`)."""
    torch.set_num_threads(1)
    suite = heldout_suite() if suite is None else suite
    if conditions is None:
        conditions = [f() for f in CONDITIONS] + list(sea or [])
    protocol = v2.protocol_commit()
    t0 = time.perf_counter()
    # the decision costs first, in this process alone (not after a pool of workers)
    cost = {"how": COST_HOW, "controllers": cost_table({e.label: e.factory for e in entries},
                                                       cost_repeats)}
    rows = (run_suite_in_processes(entry_args, conditions, suite, jobs)
            if jobs > 1 and entry_args is not None and len(conditions) > 1
            else run_suite(entries, conditions, suite))
    v2_result = {"protocol": protocol, "required_conditions": headline_condition_names(),
                 **v2.verdicts(rows, cost["controllers"], headline_condition_names())}
    return {"protocol": protocol, "v2": v2_result, "decision_cost": cost,
            "suite": [{"name": sc.name, "kind": k, "n_waypoints": len(sc.waypoints_L),
                       "length_L": round(sc.length_L, 3)} for k, sc in suite],
            "heldout_seeds": HELDOUT_SEEDS, "conditions": conditions,
            "sea_states": [c["name"] for c in conditions if c.get("sea_state")],
            "controllers": [{"label": e.label, "group": e.group, "kind": e.kind,
                             "seed": e.seed, "source": e.source} for e in entries],
            "rows": rows, "groups": group_stats(rows), "verdict": verdict(rows),
            "wall_s": round(time.perf_counter() - t0, 1),
            "load_average_at_end": [round(x, 2) for x in os.getloadavg()]}


def scenario_file_cases(files: Sequence[str], factories: dict[str, Callable[[], Any]],
                        metric_keys: Sequence[str]) -> list[dict[str, Any]]:
    """``evaluate --scenario-files``: one row per scenario file and controller.

    Rows in the shape of ``evaluate``'s ``cases`` (path = the scenario's name, wind = "calm"
    or "<speed>mps_from<deg>", the metric keys, termination) plus ``scenario_file``. Every
    file is loaded (and validated, ``ScenarioError`` naming file and field) before any run.
    """
    from kcs_guidance.runner import run_closed_loop
    scenarios = [(f, load_scenario(Path(f))) for f in files]
    rows = []
    for f, sc in scenarios:
        wind = "calm" if sc.is_calm else f"{sc.wind_speed_mps:g}mps_from{sc.wind_from_deg:g}"
        for name, make in factories.items():
            res = run_closed_loop(sc, make())
            row = {"path": sc.name, "wind": wind, "controller": name, "scenario_file": str(f)}
            for k in metric_keys:
                v = res.metrics.get(k)
                row[k] = None if isinstance(v, float) and not math.isfinite(v) else v
            row["termination"] = res.termination
            rows.append(row)
    return rows


def _parse_learned(items: Sequence[str]) -> dict[str, list[str]]:
    out = {}
    for item in items:
        name, sep, files = item.partition("=")
        if not sep or not name or not files:
            raise ValueError(f"--learned {item!r}: expected NAME=POLICY.json[,POLICY.json...]")
        out[name] = files.split(",")
    return out


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m training.benchmark", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out-dir", default=str(DEFAULT_OUT))
    ap.add_argument("--frontier", default=str(DEFAULT_FRONTIER),
                    help="PD-ILOS frontier YAML (tune_pd --frontier-budgets-deg); 'none' skips")
    ap.add_argument("--learned", nargs="*", default=[],
                    help="extra learned groups NAME=POLICY.json[,POLICY.json...]")
    ap.add_argument("--no-discover", action="store_true",
                    help="do not add the models/groups/<name>_s<k>.json groups")
    ap.add_argument("--from-json", default=None, metavar="BENCHMARK.json",
                    help="only write the tables and plots again from a saved result")
    ap.add_argument("--sea-states", nargs="+", default=None,
                    help="calm, the scenario wind and these sea states of "
                         "kcs_sim/sea_states.yaml (all = every one; none = calm and the "
                         "scenario wind only); instead of --conditions")
    ap.add_argument("--conditions", nargs="+", default=None,
                    help="conditions to run: calm, wind, sea-state names, headline (the "
                         "protocol's: the default) or all")
    ap.add_argument("--controllers", nargs="+", default=None,
                    help="controllers by name (default: " + " ".join(DEFAULT_CONTROLLERS)
                    + "): pd, pd_tuned, pd_frontier, ddpg, a training.evaluate name "
                      "(pd_wheelover, nmpc), a learned group's name, or learned (every group)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="run the conditions in this many processes (the figures are the "
                         "same; the decision costs are measured before, in one)")
    ap.add_argument("--cost-only", action="store_true",
                    help="only measure and print the cost of one decision per controller")
    return ap


def main(argv: Optional[list[str]] = None) -> int:
    args = _parser().parse_args(argv)
    if args.from_json:
        try:
            result = json.loads(Path(args.from_json).read_text())
            result["verdict"] = verdict(result["rows"])
            if "v2" in result:
                result["v2"].update(v2.verdicts(
                    result["rows"], result.get("decision_cost", {}).get("controllers", {}),
                    result["v2"]["required_conditions"]))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"benchmark: {args.from_json}: not a benchmark result ({exc})", file=sys.stderr)
            return 2
        return write_outputs(result, Path(args.out_dir))
    try:
        if args.jobs < 1:
            raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
        check_heldout()
        conditions = _conditions_of(args)
        frontier = None if args.frontier == "none" else Path(args.frontier)
        entry_args = (frontier, _parse_learned(args.learned), not args.no_discover,
                      args.controllers)
        entries = build_entries(*entry_args)
    except (ValueError, PolicyLoadError, OSError, SystemExit) as exc:
        print(f"benchmark: {exc}", file=sys.stderr)
        return 2
    if args.cost_only:
        torch.set_num_threads(1)
        cost = {"how": COST_HOW, "controllers": cost_table({e.label: e.factory for e in entries})}
        print("\n".join(v2.cost_markdown(cost)).lstrip("\n"))
        return 0
    _announce_protocol()
    result = benchmark(entries, conditions=conditions, jobs=args.jobs, entry_args=entry_args)
    publish("benchmark", headline(result), command_line("training.benchmark", argv))
    return write_outputs(result, Path(args.out_dir))


def _conditions_of(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The conditions of ``--conditions`` or ``--sea-states`` (not both; default headline)."""
    if args.conditions is not None and args.sea_states is not None:
        raise ValueError("--conditions and --sea-states: give one of them")
    if args.sea_states is None:
        return conditions_from(args.conditions or ["headline"])
    if args.sea_states == ["none"]:
        return [f() for f in CONDITIONS]
    seas = None if args.sea_states == ["all"] else args.sea_states
    return [f() for f in CONDITIONS] + sea_conditions(seas)


def _announce_protocol() -> None:
    """Print the protocol file's commit (a warning on stderr when it is uncommitted)."""
    p = v2.protocol_commit()
    print(f"benchmark: protocol v2 {p['file']} at commit {p['commit']}")
    if p.get("warning"):
        print(f"benchmark: WARNING: {p['warning']}", file=sys.stderr)


def write_outputs(result: dict[str, Any], out: Path) -> int:
    """benchmark.json, benchmark.md, pareto.png and sea_states.png in ``out``; prints the
    tables and the verdict."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "benchmark.json").write_text(json.dumps(result, indent=2) + "\n")
    md = markdown(result)
    (out / "benchmark.md").write_text(
        "# Held-out benchmark (`python -m training.benchmark`)\n\n" + md)
    pareto_plot(result, out / "pareto.png")
    wrote = [out / "benchmark.json", out / "benchmark.md", out / "pareto.png"]
    if sea_plot(result, out / "sea_states.png"):
        wrote.append(out / "sea_states.png")
    print(md)
    print(f"wrote {', '.join(map(str, wrote))} ({result['wall_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
