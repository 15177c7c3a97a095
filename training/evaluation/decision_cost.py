"""The cost of one decision of a controller [us]: benchmark protocol v2
(``docs/benchmark/protocol.md``), reported by ``python -m training.benchmark``
(``--cost-only`` for this table alone).

A fixed set of ship states: the paper's PD-ILOS on a fixed three-corner path (90, 120 and
60 deg turns, 10 L legs; no held-out seed, no random draw), every k-th state of its first
80 % (before any controller's switching rule can end the path), ``N_STATES`` in all. Per
controller: a fresh controller is reset on that path at the first state, then ``act`` is
called on the states in their order (the order a ship meets them, so that warm starts and
integrators behave as in a run), one pass as warm-up (JIT compilation, caches), then
``repeats`` timed passes, each from a fresh reset. The figure is the median (and the 99th
percentile) of the time of one ``act`` call, ``time.perf_counter_ns``, in the calling process
(the benchmark sets torch to one thread): one core of the machine that ran it.
"""

from __future__ import annotations

import math
import time
from functools import lru_cache
from typing import Any, Callable

import numpy as np

from kcs_guidance.controllers import CONTROL_PERIOD_ND, PDILOSController
from kcs_guidance.paths import Scenario
from kcs_guidance.runner import run_closed_loop

N_STATES = 200
#: how the figures were measured, for the tables
HOW = ("Median (p99) time of one `act` call [us], `time.perf_counter_ns`, one thread, on "
       "200 fixed states of the paper PD-ILOS on a fixed three-corner path (90/120/60 deg, "
       "10 L legs), after one warm-up pass, 3 timed passes "
       "(training.evaluation.decision_cost; `python -m training.benchmark --cost-only`).")
#: the fixed path of the cost measurement: turns [deg] and leg lengths [L]
COST_PATH_TURNS_DEG = (90.0, -120.0, 60.0)
COST_PATH_LEGS_L = (10.0, 10.0, 10.0, 10.0)


def cost_path() -> Scenario:
    """The fixed path of the cost measurement (calm, from the origin heading north)."""
    from training.evaluation.heldout import polyline_from_turns
    wp = polyline_from_turns(0.0, [math.radians(t) for t in COST_PATH_TURNS_DEG],
                             list(COST_PATH_LEGS_L))
    return Scenario(name="decision_cost_path", waypoints_L=wp,
                    description="fixed path of the decision-cost measurement")


@lru_cache(maxsize=1)
def cost_states() -> tuple[Scenario, np.ndarray]:
    """(path, states (N_STATES, 7)): see the module doc."""
    sc = cost_path()
    states = run_closed_loop(sc, PDILOSController()).states_nd
    idx = np.linspace(0, int(0.8 * (len(states) - 1)), N_STATES).astype(int)
    return sc, states[idx].copy()


def _one_pass(ctrl: Any, sc: Scenario, states: np.ndarray, dt_nd: float) -> np.ndarray:
    ctrl.reset(np.array(sc.waypoints_L), states[0].copy())
    out = np.empty(len(states))
    for i, s in enumerate(states):
        x = s.copy()
        t0 = time.perf_counter_ns()
        ctrl.act(x, dt_nd)
        out[i] = time.perf_counter_ns() - t0
    return out


def decision_cost_us(make_controller: Callable[[], Any], repeats: int = 3,
                     dt_nd: float = CONTROL_PERIOD_ND) -> dict[str, float]:
    """Median and 99th percentile [us] of one ``act`` over the fixed states (module doc)."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats!r}")
    sc, states = cost_states()
    _one_pass(make_controller(), sc, states, dt_nd)               # warm-up, not counted
    ns = np.concatenate([_one_pass(make_controller(), sc, states, dt_nd)
                         for _ in range(repeats)])
    return {"median_us": float(np.median(ns) / 1e3), "p99_us": float(np.percentile(ns, 99) / 1e3),
            "n_calls": int(len(ns))}


def cost_table(named: dict[str, Callable[[], Any]], repeats: int = 3
               ) -> dict[str, dict[str, float]]:
    """{label: decision_cost_us} for each named controller factory, in order."""
    return {label: decision_cost_us(make, repeats) for label, make in named.items()}
