"""Closed-loop benchmark of the NMPC path follower: decision time, fallbacks, tracking.

Runs :class:`kcs_nmpc.nmpc.NMPCController` (default configuration) and PD-ILOS
(``kcs_guidance.controllers.PDILOSController``, the paper's gains) through
``kcs_guidance.runner.run_closed_loop`` on development paths (never the held-out suite):

* ``ellipse_calm``, ``eight_calm``: the paper's scenarios (``kcs_guidance/scenarios``);
* ``val_3``: validation path 3 of ``training``'s ValidationConfig (seed 20240; turns of -46
  and -58 deg in a row), its waypoints copied here because this package does not import
  ``training``;
* ``corner_150``: ours, 10 L north, a 150 deg turn to starboard, 10 L (the sharp-corner case:
  wheel-over distance R tan(75 deg) = 5.6 L at R = 1.5 L).

Prints the horizon and solver settings, the decision time over all decisions of all paths
(median / p95 / p99 / max, wall clock and thread CPU time, first decisions with their cold
start included), the fallbacks, and per path the RMS cross-track error and rudder effort of
both controllers. One thread: the BLAS/OpenMP pools are set to 1 before numpy loads (and the
CasADi code is single-threaded); ``--pin-cpu K`` also pins the process to CPU K.

Run: ``python -m kcs_nmpc.bench [--json PATH] [--paths NAME_OR_FILE ...] [--no-pd]``
"""

import os

# the thread pools read these at import: set before numpy / numba load (one core measured)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
from datetime import datetime, timezone  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Dict, List, Optional, Sequence  # noqa: E402

import numpy as np  # noqa: E402

from kcs_common.results import command_line, commit, machine, publish  # noqa: E402
from kcs_guidance.controllers import PDILOSController  # noqa: E402
from kcs_guidance.paths import Scenario, load_scenario  # noqa: E402
from kcs_guidance.runner import run_closed_loop  # noqa: E402
from kcs_nmpc.nmpc import NMPCConfig, NMPCController  # noqa: E402

VAL_3_WAYPOINTS_L = (
    (8.725046223027379, -2.8743290071294125), (11.024900798202943, -7.581302106186616),
    (7.35472279957416, -13.496798727759899), (7.072990990253365, -19.98757490073634),
    (3.022407343689099, -25.320727376059743), (-0.6833642230448991, -29.125200787159336))
DEFAULT_PATHS = ("ellipse_calm", "eight_calm", "val_3", "corner_150")
_METRICS = ("rms_cte_L", "max_cte_L", "mean_abs_rudder_deg", "rudder_rate_rms_deg_s",
            "waypoints_reached", "n_waypoints")


def corner_scenario(turn_deg: float, leg_L: float = 10.0) -> Scenario:
    """Start at the origin heading north, ``leg_L`` north, turn ``turn_deg`` (> 0 to
    starboard), ``leg_L`` more."""
    a = math.radians(turn_deg)
    p1 = np.array([leg_L, 0.0])
    return Scenario(name=f"corner_{turn_deg:g}", waypoints_L=np.array(
        [p1, p1 + leg_L * np.array([math.cos(a), math.sin(a)])]),
        description=f"{leg_L:g} L north, a {turn_deg:g} deg turn, {leg_L:g} L (kcs_nmpc.bench)")


def bench_scenario(name: str) -> Scenario:
    """A benchmark path by name (see the module doc), or any scenario name or file."""
    if name == "val_3":
        return Scenario(name="val_3", waypoints_L=np.array(VAL_3_WAYPOINTS_L),
                        description="validation path 3 (training ValidationConfig, seed 20240)")
    if name.startswith("corner_"):
        return corner_scenario(float(name.split("_", 1)[1]))
    return load_scenario(name)


def _row(result) -> Dict[str, Any]:
    m = result.metrics
    row = {k: m.get(k) for k in _METRICS}
    row["termination"] = result.termination
    return row


def run_path(scenario: Scenario, config: NMPCConfig, with_pd: bool) -> Dict[str, Any]:
    """NMPC (and PD-ILOS) on one path: metrics, the NMPC's counters and its decision times."""
    nmpc = NMPCController(config)
    res = run_closed_loop(scenario, nmpc)
    out = {"path": scenario.name, "nmpc": {**_row(res), **nmpc.stats.summary()},
           "_times": (nmpc.stats.decision_times_s, nmpc.stats.decision_cpu_s)}
    if with_pd:
        out["pd"] = _row(run_closed_loop(scenario, PDILOSController()))
    return out


def _percentiles_ms(times_s: Sequence[float]) -> Dict[str, float]:
    t = np.asarray(times_s) * 1e3
    return {label: float(np.percentile(t, q))
            for label, q in (("median", 50), ("p95", 95), ("p99", 99), ("max", 100))}


def _environment() -> Dict[str, Any]:
    """Machine, threads, date and commit of this run."""
    env = {"machine": {**machine(), "processor": platform.processor()},
           "threads": {v: os.environ.get(v) for v in ("OMP_NUM_THREADS",
                                                      "OPENBLAS_NUM_THREADS",
                                                      "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")},
           "date_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
           "commit": commit()}
    if hasattr(os, "sched_getaffinity"):
        env["threads"]["cpu_affinity"] = sorted(os.sched_getaffinity(0))
    return env


def run_bench(names: Sequence[str], config: NMPCConfig, with_pd: bool = True
              ) -> Dict[str, Any]:
    """The benchmark figures (JSON-ready) of the NMPC on the paths ``names``."""
    rows = [run_path(bench_scenario(n), config, with_pd) for n in names]
    wall = [t for r in rows for t in r["_times"][0]]
    cpu = [t for r in rows for t in r["_times"][1]]
    for r in rows:
        del r["_times"]
    return {"config": config.to_dict(), "horizon_nd": config.horizon_nd,
            "decision_ms": _percentiles_ms(wall), "decision_cpu_ms": _percentiles_ms(cpu),
            "decisions": len(wall),
            "solve_failures": sum(r["nmpc"]["solve_failures"] for r in rows),
            "fallback_count": sum(r["nmpc"]["fallback_count"] for r in rows),
            "paths": rows, **_environment()}


def _fmt(v: Any, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def print_report(fig: Dict[str, Any]) -> None:
    """The figures as text: settings, decision times, per-path table."""
    c = fig["config"]
    print(f"NMPC: horizon N = {c['horizon_steps']} x {c['step_nd']} = {fig['horizon_nd']:g} "
          f"L/U_des, {c['substeps']} RK4 sub-steps, QP {c['qp_solver']} (condensed, dense), "
          f"{c['sqp_iterations']} SQP iteration(s) per decision ({c['cold_start_iterations']} "
          f"at a path's first), compiled={c['compiled']}")
    print(f"threads: {fig['threads']}; cpu: {fig['machine'].get('cpu')}; load average "
          f"{fig['machine'].get('load_average')}")
    for key, label in (("decision_ms", "wall"), ("decision_cpu_ms", "thread CPU")):
        d = fig[key]
        print(f"decision time ({label}) over {fig['decisions']} decisions: median "
              f"{d['median']:.2f} ms, p95 {d['p95']:.2f}, p99 {d['p99']:.2f}, max "
              f"{d['max']:.2f} ms")
    print(f"solve failures {fig['solve_failures']}, fallbacks {fig['fallback_count']}")
    print("| path | end | RMS cte NMPC [L] | PD-ILOS [L] | mean abs rudder NMPC / PD [deg] | "
          "rudder rate RMS NMPC / PD [deg/s] | waypoints (0.5 L) NMPC / PD |")
    print("|---|---|---:|---:|---|---|---|")
    for r in fig["paths"]:
        n, p = r["nmpc"], r.get("pd", {})
        print(f"| {r['path']} | {n['termination']} | {_fmt(n['rms_cte_L'], '.3f')} | "
              f"{_fmt(p.get('rms_cte_L'), '.3f')} | {_fmt(n['mean_abs_rudder_deg'], '.2f')} / "
              f"{_fmt(p.get('mean_abs_rudder_deg'), '.2f')} | "
              f"{_fmt(n['rudder_rate_rms_deg_s'], '.3f')} / "
              f"{_fmt(p.get('rudder_rate_rms_deg_s'), '.3f')} | {n['waypoints_reached']} / "
              f"{p.get('waypoints_reached', '-')} of {n['n_waypoints']} |")


def main(argv: Optional[List[str]] = None) -> int:
    """CLI entry point (see the module doc)."""
    ap = argparse.ArgumentParser(prog="python -m kcs_nmpc.bench",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--paths", nargs="+", default=list(DEFAULT_PATHS),
                    help="benchmark paths, scenario names or files (default: %(default)s)")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    ap.add_argument("--no-pd", action="store_true", help="skip the PD-ILOS comparison runs")
    ap.add_argument("--pin-cpu", type=int, default=None, help="pin the process to this CPU")
    args = ap.parse_args(argv)
    if args.pin_cpu is not None:
        os.sched_setaffinity(0, {args.pin_cpu})
    fig = run_bench(args.paths, NMPCConfig(), with_pd=not args.no_pd)
    fig["command"] = command_line("kcs_nmpc.bench", argv)
    print_report(fig)
    publish("nmpc_bench", fig, fig["command"])
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(fig, indent=1) + "\n")
        print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
