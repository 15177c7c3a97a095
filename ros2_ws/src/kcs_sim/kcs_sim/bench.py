"""Speed and accuracy benchmark of the compiled KCS stepper, all measured in one run.

- baseline: ``scipy.integrate.solve_ivp`` (RK45, scipy's default rtol=1e-3, atol=1e-6, as the
  paper group's code calls it) over one 0.3 nd step per call, one ship, right-hand side
  :func:`kcs_sim.model.derivative_nd`;
- single: :func:`kcs_sim.model.step_nd` over 0.3 nd with 3 RK4 sub-steps, one ship;
- batched: ``step_nd`` on (N, 7) batches, N = 64, 256, 1024, a different rudder per ship;
- disturbed: the single ship and the batches again with every disturbance on (Blendermann
  wind of 15 m/s, a 1 m/s current, slow propeller revolutions; per-ship arrays in the batch),
  reported beside the calm figures with the ratio disturbed / calm of the same run;
- accuracy: position error at t' = 60 of a 35 deg turn (dt 0.3, 3 sub-steps) against
  solve_ivp (DOP853, rtol=1e-10, atol=1e-12), in ship lengths.

All timed runs are the 35 deg starboard turn (or rudders spread over +-35 deg for the batch),
after a JIT warm-up; the calm and the disturbed case of each size are timed in alternating
windows (their ratio is robust to a change of load); the baseline, the single ship and N = 64 run on one core, N >= 128
(``kcs_sim.model.PARALLEL_MIN_SHIPS``) on all cores (``threads`` in the output), each for a fixed wall-clock budget split in 5 windows of
which the fastest counts (for every case alike, the baseline included).

Run: ``python -m kcs_sim.bench [--json] [--budget-s 1.5]``
"""

import argparse
import json
import math
import sys
import time
from typing import Callable, Dict, List, Optional

import numba
import numpy as np
from scipy.integrate import solve_ivp

from kcs_common.results import command_line, publish
from kcs_sim.model import PARALLEL_MIN_SHIPS, derivative_nd, initial_state, step_nd

DT_ND = 0.3
SUBSTEPS = 3
BATCH_SIZES = (64, 256, 1024)
DELTA_C_RAD = math.radians(35.0)
TURN_T_ND = 60.0
#: the disturbances of the "disturbed" cases: Blendermann wind, current, slow propeller
DISTURBED = dict(wind_model="blendermann", current_speed_nd=1.0 / 12.35, current_to_rad=2.0,
                 propeller_rps=1.2)
WIND_ND, WIND_TO_RAD = 15.0 / 12.35, -1.0


def _rate(run_chunk: Callable[[], int], budget_s: float, windows: int = 5) -> float:
    """Best rate [ship-steps/s] over ``windows`` equal slices of budget_s.

    ``run_chunk`` does some steps and returns how many. The best window is reported (the usual
    min-time rule) because the machine may be shared: other load only ever slows a window.
    """
    best = 0.0
    for _ in range(windows):
        done = 0
        t0 = time.perf_counter()
        while True:
            done += run_chunk()
            elapsed = time.perf_counter() - t0
            if elapsed >= budget_s / windows:
                break
        best = max(best, done / elapsed)
    return best


def _rate_pair(chunk_a: Callable[[], int], chunk_b: Callable[[], int], budget_s: float,
               windows: int = 5) -> tuple:
    """Best rates of two cases timed in alternating windows (a, b, a, b, ...), so that a load
    change on a shared machine hits both alike; each case gets ``budget_s`` in all."""
    best_a = best_b = 0.0
    for _ in range(windows):
        best_a = max(best_a, _rate(chunk_a, budget_s / windows, 1))
        best_b = max(best_b, _rate(chunk_b, budget_s / windows, 1))
    return best_a, best_b


def _baseline_chunk() -> Callable[[], int]:
    state = [initial_state()]

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        return derivative_nd(y, DELTA_C_RAD)

    def chunk() -> int:
        y = state[0]
        for _ in range(20):
            y = solve_ivp(rhs, (0.0, DT_ND), y, method="RK45").y[:, -1]
        state[0] = y
        return 20
    return chunk


def _single_chunk(disturbed: bool = False) -> Callable[[], int]:
    state = [initial_state()]
    wind, kw = ((WIND_ND, WIND_TO_RAD), DISTURBED) if disturbed else ((0.0, 0.0), {})

    def chunk() -> int:
        y = state[0]
        for _ in range(2000):
            y = step_nd(y, DELTA_C_RAD, DT_ND, wind[0], wind[1], SUBSTEPS, **kw)
        state[0] = y
        return 2000
    return chunk


def _batch_chunk(n: int, disturbed: bool = False) -> Callable[[], int]:
    state = [np.tile(initial_state(), (n, 1))]
    delta_c = np.linspace(-DELTA_C_RAD, DELTA_C_RAD, n)
    calls = max(1, 20000 // n)
    wind, kw = (0.0, 0.0), {}
    if disturbed:   # a different wind, current and revolutions per ship
        spread = np.linspace(0.8, 1.2, n)
        wind = (WIND_ND * spread, WIND_TO_RAD * spread)
        kw = dict(DISTURBED, current_speed_nd=DISTURBED["current_speed_nd"] * spread,
                  current_to_rad=DISTURBED["current_to_rad"] * spread,
                  propeller_rps=DISTURBED["propeller_rps"] * spread)

    def chunk() -> int:
        y = state[0]
        for _ in range(calls):
            y = step_nd(y, delta_c, DT_ND, wind[0], wind[1], SUBSTEPS, **kw)
        state[0] = y
        return calls * n
    return chunk


def turn_error_L(dt_nd: float = DT_ND, substeps: int = SUBSTEPS, t_nd: float = TURN_T_ND) -> float:
    """Position error [L] at t_nd of the 35 deg turn: step_nd vs solve_ivp (rtol 1e-10)."""
    s0 = initial_state()
    steps = int(round(t_nd / dt_nd))
    y = s0
    for _ in range(steps):
        y = step_nd(y, DELTA_C_RAD, dt_nd, substeps=substeps)
    ref = solve_ivp(lambda _t, z: derivative_nd(z, DELTA_C_RAD), (0.0, steps * dt_nd), s0,
                    method="DOP853", rtol=1e-10, atol=1e-12)
    return float(math.hypot(y[3] - ref.y[3, -1], y[4] - ref.y[4, -1]))


def run(budget_s: float = 1.5) -> Dict:
    """Measure everything; return the JSON-ready result dictionary."""
    # warm-up: load or compile the kernels and scipy's machinery
    _baseline_chunk()()
    for disturbed in (False, True):
        _single_chunk(disturbed)()
        for n in BATCH_SIZES:
            _batch_chunk(n, disturbed)()
    base = _rate(_baseline_chunk(), budget_s)
    single, single_d = _rate_pair(_single_chunk(), _single_chunk(True), budget_s)
    result: Dict = {
        "baseline_steps_per_s": base,
        "single": {"steps_per_s": single, "ratio": single / base},
        "batched": {},
        "disturbed": {"single": {"steps_per_s": single_d, "ratio": single_d / base,
                                 "vs_calm": single_d / single}, "batched": {}},
    }
    for n in BATCH_SIZES:
        rate, rate_d = _rate_pair(_batch_chunk(n), _batch_chunk(n, True), budget_s)
        result["batched"][str(n)] = {"ship_steps_per_s": rate, "ratio": rate / base}
        result["disturbed"]["batched"][str(n)] = {"ship_steps_per_s": rate_d,
                                                  "ratio": rate_d / base,
                                                  "vs_calm": rate_d / rate}
    result["turn_error_L"] = turn_error_L()
    result["threads"] = {"batched_from_N": PARALLEL_MIN_SHIPS, "count": numba.get_num_threads()}
    return result


def _table(res: Dict) -> str:
    lines: List[str] = [
        "KCS MMG stepper benchmark (dt 0.3 nd, 3 RK4 sub-steps; one thread)",
        f"{'case':<34}{'ship-steps/s':>16}{'x baseline':>12}",
        f"{'solve_ivp RK45, 1 ship (baseline)':<34}{res['baseline_steps_per_s']:>16,.0f}"
        f"{1.0:>12.1f}",
        f"{'step_nd, 1 ship':<34}{res['single']['steps_per_s']:>16,.0f}"
        f"{res['single']['ratio']:>12.1f}",
    ]
    for n, r in res["batched"].items():
        lines.append(f"{'step_nd, batch N=' + n:<34}{r['ship_steps_per_s']:>16,.0f}"
                     f"{r['ratio']:>12.1f}")
    dist = res["disturbed"]
    lines.append("with disturbances (Blendermann wind, current, slow propeller):"
                 f"{'':>1}{'x calm':>12}")
    lines.append(f"{'step_nd, 1 ship':<34}{dist['single']['steps_per_s']:>16,.0f}"
                 f"{dist['single']['vs_calm']:>12.2f}")
    for n, r in dist["batched"].items():
        lines.append(f"{'step_nd, batch N=' + n:<34}{r['ship_steps_per_s']:>16,.0f}"
                     f"{r['vs_calm']:>12.2f}")
    lines.append(f"35 deg turn position error at t'={TURN_T_ND:g}: {res['turn_error_L']:.2e} L")
    return "\n".join(lines)


def main(argv: Optional[List[str]] = None) -> int:
    """CLI entry point; prints the table or, with --json, the result dictionary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--budget-s", type=float, default=1.5,
                        help="wall-clock seconds per timed case (default 1.5)")
    args = parser.parse_args(argv)
    if not args.budget_s > 0.0:
        parser.error("--budget-s must be > 0")
    res = run(args.budget_s)
    print(json.dumps(res) if args.json else _table(res))
    publish("sim_bench", res, command_line("kcs_sim.bench", argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
