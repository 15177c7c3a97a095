"""How PD-ILOS and DDPG degrade under command faults, in process.

    python -m training.faults [--scenarios ellipse_calm eight_calm quadrant_1]
        [--hold-limit-steps 3] [--seeds 0 1 2] [--policy PATH] [--json]

It prints the table and writes it to ``docs/results/faults.json`` (``kcs_common.results``).
``python -m training.evaluate`` reports the same table (section ``faults``, from
:func:`fault_table` with these defaults); ``--no-faults`` leaves it out there.

Each case runs the controller against :class:`kcs_sim.simulator_core.SimulatorCore` with a
:class:`kcs_sim.faults.FaultStage`: the same command path as the ROS simulator node with its
``fault_*`` parameters (lockstep), so a graph run with those parameters gives the same states.
Without faults the loop equals ``kcs_guidance.runner.run_closed_loop`` (tests/unit/test_faults.py).
Faults: latency 0, 1, 3 steps (0.3 L/U = 5.6 s each) and 10 % dropped commands (seeds
``--seeds``, mean over them). A miss is held for at most ``--hold-limit-steps`` steps, then the
rudder goes amidships. Metrics: kcs_guidance.metrics (cross-track error to the polyline).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from kcs_common.results import command_line, publish
from kcs_drl_agent.controller import DDPGController
from kcs_guidance.controllers import CONTROL_PERIOD_ND, PDILOSController
from kcs_guidance.metrics import compute_metrics
from kcs_guidance.paths import load_scenario
from kcs_guidance.runner import default_max_time_nd
from kcs_sim.constants import TIME_SCALE_S
from kcs_sim.faults import FaultConfig, FaultStage
from kcs_sim.model import DELTA, X, Y, initial_state
from kcs_sim.simulator_core import SimulatorCore

DEFAULT_SCENARIOS = ('quadrant_1', 'ellipse_calm', 'eight_calm')
DEFAULT_SEEDS = (0, 1, 2)
DEFAULT_HOLD_LIMIT_STEPS = 3
CONTROLLERS = ('pd', 'ddpg')
#: (label, FaultConfig without seed) of the table
CONDITIONS = (('none', FaultConfig()), ('latency 1 step', FaultConfig(latency_steps=1)),
              ('latency 3 steps', FaultConfig(latency_steps=3)),
              ('10 % drops', FaultConfig(drop_probability=0.1)))


def run_with_faults(scenario, controller, faults: FaultConfig, hold_limit_steps: int = 3,
                    dt_nd: float = CONTROL_PERIOD_ND, substeps: int = 3) -> Dict[str, Any]:
    """One calm-water run through SimulatorCore + FaultStage: states (k+1, 7), the core's
    miss counter, and whether the controller finished within the runner's time budget."""
    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    core = SimulatorCore(dt_nd=dt_nd, substeps=substeps, controller=controller.name,
                         on_timeout='hold', faults=FaultStage(faults) if faults.active else None,
                         hold_limit_steps=hold_limit_steps)
    core.reset(initial_state(u_nd=sc.start_u_nd, x_L=sc.start_x_L, y_L=sc.start_y_L,
                             psi_rad=sc.start_psi_rad))
    controller.reset(sc.waypoints_L, core.state_nd.copy())
    n_max = int(math.ceil(default_max_time_nd(sc) / dt_nd - 1e-9))
    states = [core.state_nd.copy()]
    while core.step_index < n_max and not controller.finished:
        command = controller.act(core.state_nd.copy(), dt_nd)
        if controller.finished:
            break
        core.submit_command(controller.name, float(command), core.step_index)
        core.advance()
        states.append(core.state_nd.copy())
    return {'states_nd': np.array(states), 'finished': bool(controller.finished),
            'misses': core.command_timeouts, 'scenario': sc}


def case_row(scenario: str, name: str, label: str, faults: FaultConfig, seeds: Sequence[int],
             hold_limit_steps: int, policy: Optional[str] = None) -> Dict[str, Any]:
    """The metrics of one controller and condition on one scenario (mean over seeds when the
    condition drops commands); ``policy``: the DDPG policy file (None: the shipped one)."""
    rows = []
    for seed in (seeds if faults.drop_probability > 0 else [0]):
        ctrl = PDILOSController() if name == 'pd' else DDPGController.from_file(policy)
        cfg = FaultConfig(faults.latency_steps, faults.drop_probability, seed,
                          faults.freeze_at_step)
        run = run_with_faults(scenario, ctrl, cfg, hold_limit_steps)
        s, sc = run['states_nd'], run['scenario']
        t_s = CONTROL_PERIOD_ND * TIME_SCALE_S * np.arange(len(s))
        m = compute_metrics(t_s, s[:, X], s[:, Y], s[:, DELTA], sc.waypoints_L,
                            start_xy_L=sc.start_xy_L)
        rows.append({'finished': run['finished'], 'misses': run['misses'], **m})
    out = {'scenario': scenario, 'controller': name, 'condition': label,
           'runs': len(rows), 'finished': sum(r['finished'] for r in rows)}
    for key in ('rms_cte_L', 'max_cte_L', 'mean_abs_rudder_deg', 'time_s', 'misses'):
        out[key] = float(np.mean([r[key] for r in rows]))
    return out


def fault_table(scenarios: Sequence[str] = DEFAULT_SCENARIOS,
                seeds: Sequence[int] = DEFAULT_SEEDS,
                hold_limit_steps: int = DEFAULT_HOLD_LIMIT_STEPS,
                policy: Optional[str] = None) -> Dict[str, Any]:
    """Every scenario x controller (pd, ddpg) x condition (CONDITIONS): the rows of the
    degradation table with the settings they were made with."""
    rows = [case_row(sc, name, label, cfg, seeds, hold_limit_steps, policy)
            for sc in scenarios for name in CONTROLLERS for label, cfg in CONDITIONS]
    return {'scenarios': list(scenarios), 'seeds': list(seeds),
            'hold_limit_steps': hold_limit_steps, 'rows': rows}


def table(rows: List[Dict[str, Any]]) -> str:
    """Markdown table of the rows."""
    lines = ['| scenario | controller | condition | finished | rms CTE [L] | max CTE [L] | '
             'mean abs rudder [deg] | time [s] | misses |', '|' + '---|' * 9]
    for r in rows:
        lines.append(f"| {r['scenario']} | {r['controller']} | {r['condition']} | "
                     f"{r['finished']}/{r['runs']} | {r['rms_cte_L']:.3f} | "
                     f"{r['max_cte_L']:.3f} | {r['mean_abs_rudder_deg']:.2f} | "
                     f"{r['time_s']:.0f} | {r['misses']:.1f} |")
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m training.faults',
                                 description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenarios', nargs='+', default=list(DEFAULT_SCENARIOS))
    ap.add_argument('--hold-limit-steps', type=int, default=DEFAULT_HOLD_LIMIT_STEPS)
    ap.add_argument('--seeds', type=int, nargs='+', default=list(DEFAULT_SEEDS))
    ap.add_argument('--policy', default=None, help='DDPG policy .json (default shipped)')
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args(argv)
    result = fault_table(args.scenarios, args.seeds, args.hold_limit_steps, args.policy)
    rows = result['rows']
    publish('faults', result, command_line('training.faults', argv))
    print(json.dumps(rows, indent=1) if args.json else table(rows))
    return 0


if __name__ == '__main__':
    sys.exit(main())
