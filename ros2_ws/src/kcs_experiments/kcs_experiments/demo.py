"""The main job (`make demo`): PD-ILOS vs DDPG through the ROS 2 graph, recorded and compared.

1. For the ellipse and the eight, calm and wind, for PD-ILOS and DDPG: run the scenario through
   the graph in lockstep (kcs_experiments.scenario_runner), recorded to MCAP under the run folder.
2. A real-time run (speed-up factor) with the controller swapped from PD to DDPG half way.
3. The comparison (kcs_experiments.compare) reads only the recordings and writes report.md,
   summary.json and the figures; its table is printed.
4. A cross-check: the same cases in process (kcs_guidance.runner + the same controllers); the
   RMS cross-track errors of the recordings must equal them (lockstep is exact).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import List, Optional

from kcs_common.results import command_line, publish

# Run folders go under the project root (env.sh sets KCS_ROOT), else the working directory.
ROOT = Path(os.environ.get('KCS_ROOT') or os.getcwd())
CASES = [('ellipse', 'calm'), ('ellipse', 'wind'), ('eight', 'calm'), ('eight', 'wind')]
CONTROLLERS = ('pd', 'ddpg')


def in_process_rms(path: str, wind: str, controller: str, policy: Optional[str] = None) -> float:
    """RMS cross-track error [L] of the same case run in process (no ROS), same controllers."""
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop

    ctrl = PDILOSController() if controller == 'pd' else DDPGController.from_file(policy)
    return float(run_closed_loop(f'{path}_{wind}', ctrl).metrics['rms_cte_L'])


def _say(text: str) -> None:
    print(text, flush=True)


def _run_folder(out_arg: Optional[str]) -> Path:
    """The demo's run folder (new), with ``runs/latest`` pointing at it."""
    stamp = datetime.now(timezone.utc).strftime('%Y%m%d_%H%M%S')
    out = Path(out_arg) if out_arg else ROOT / 'runs' / f'demo_{stamp}'
    out.mkdir(parents=True, exist_ok=False)
    latest = ROOT / 'runs' / 'latest'
    if latest.is_symlink() or not latest.exists():
        if latest.is_symlink():
            latest.unlink()
        latest.symlink_to(out.resolve())
    return out


def run_lockstep_cases(out: Path, policy: Optional[str] = None) -> List[str]:
    """Every case x controller through the graph in lockstep; the names not completed."""
    from kcs_experiments.scenario_runner import run_scenario

    runs = [(p, w, ctl) for p, w in CASES for ctl in CONTROLLERS]
    _say(f'[demo] {len(runs)} lockstep runs + 1 real-time swap run -> {out}')
    failures = []
    for i, (path, wind, ctl) in enumerate(runs, 1):
        name = f'{path}_{wind}_{ctl}'
        s = run_scenario(f'{path}_{wind}', ctl, out / name, log=_say,
                         agent_model=policy if ctl == 'ddpg' else None)
        rtf = s['real_time_factor'] or 0.0
        verdict = 'completed' if s['completed'] else s['end_reason']
        _say(f'[demo] {i}/{len(runs)} {name:22s} {verdict:>10s}'
             f"  sim {s['sim_time_s']:7.0f} s  wall {s['wall_time_s']:5.1f} s  "
             f'real-time factor {rtf:6.0f}x')
        if not s['completed']:
            failures.append(name)
    return failures


def run_realtime_swap(out: Path, speed_up: float) -> None:
    """The ellipse in real time at ``speed_up``, PD-ILOS swapped to DDPG half way."""
    from kcs_experiments.scenario_runner import run_scenario

    name = 'ellipse_calm_swap_realtime'
    half = 0.5 * _path_time_estimate_s('ellipse_calm')
    _say(f'[demo] real-time run at {speed_up:.0f}x, PD -> DDPG requested from t = {half:.0f} s')
    s = run_scenario('ellipse_calm', 'pd', out / name, mode='realtime', speed_up=speed_up,
                     swap_at_s=half, swap_to='ddpg', log=_say)
    if 'swap' in s:
        _say(f"[demo] {name}: swap PD-ILOS -> DDPG at step {s['swap'].get('at_step', '?')}, "
             f"t = {s['swap']['at_time_s']:.1f} s (from the recording)")
    elif 'swap_not_done' in s:
        _say(f"[demo] {name}: no swap was made ({s['swap_not_done']['not_done']})")
    _say(f"[demo] {name}: {'completed' if s['completed'] else s['end_reason']}, "
         f"wall {s['wall_time_s']:.1f} s, real-time factor {s['real_time_factor']:.0f}x")


def cross_check(summary: dict, policy: Optional[str] = None) -> float:
    """Largest |recorded - in-process| RMS cross-track error [L] over the lockstep cases."""
    _say('[demo] cross-check against the in-process runs (lockstep must be exact):')
    worst = 0.0
    for case in summary['cases']:
        if case['controller'] not in CONTROLLERS or case['path'] not in ('ellipse', 'eight'):
            continue
        ref = in_process_rms(case['path'], case['wind'], case['controller'], policy)
        diff = abs(ref - case['rms_cte_L'])
        worst = max(worst, diff)
        _say(f"  {case['path']:8s} {case['wind']:5s} {case['controller']:5s} recorded "
             f"{case['rms_cte_L']:.9f} L  in-process {ref:.9f} L  |diff| {diff:.2e}")
    _say(f'[demo] largest |diff| {worst:.2e} L ({"OK" if worst <= 1e-6 else "ABOVE 1e-6"})')
    return worst


def demo_figures(summary: dict, worst_diff_L: float, failures: List[str],
                 policy: Optional[str], wall_s: float) -> dict:
    """The demo's generated result: each lockstep case's error and rudder from the recordings,
    the largest recorded-vs-in-process difference [L], the runs not completed, the wall time."""
    keys = ('path', 'wind', 'controller', 'rms_cte_L', 'max_cte_L', 'mean_abs_rudder_deg',
            'rudder_rate_rms_deg_s', 'completed')
    cases = [{k: case.get(k) for k in keys} for case in summary['cases']
             if case['controller'] in CONTROLLERS]
    return {'cases': cases, 'cross_check_max_diff_L': worst_diff_L, 'not_completed': failures,
            'policy': policy or 'ddpg_paper (shipped default)', 'wall_s': round(wall_s, 1)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', default=None, help='run folder (default runs/demo_<time>)')
    parser.add_argument('--speed-up', type=float, default=200.0,
                        help='speed-up of the real-time swap demonstration')
    parser.add_argument('--skip-realtime', action='store_true')
    parser.add_argument('--policy', default=None,
                        help='policy .json of the learned controller (default: the shipped DDPG; '
                             'e.g. ros2_ws/src/kcs_drl_agent/models/sac_paper.json)')
    args = parser.parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from kcs_experiments.compare import main as compare_main

    out = _run_folder(args.out)
    t0 = time.monotonic()
    failures = run_lockstep_cases(out, args.policy)
    if not args.skip_realtime:
        run_realtime_swap(out, args.speed_up)
    report = out / 'report'
    rc = compare_main(['--runs', str(out), '--out', str(report)])
    if rc:
        print('[demo] comparison failed', file=sys.stderr)
        return rc
    summary = json.loads((report / 'summary.json').read_text())
    worst = cross_check(summary, args.policy)
    _say(f'[demo] report: {report / "report.md"}; total {time.monotonic() - t0:.0f} s')
    publish('demo', demo_figures(summary, worst, failures, args.policy, time.monotonic() - t0),
            command_line('kcs_experiments.demo', argv))
    if failures:
        print(f'[demo] runs not completed: {failures}', file=sys.stderr)
        return 1
    return 0 if worst <= 1e-6 else 1


def _path_time_estimate_s(scenario: str) -> float:
    """Simulated seconds to sail the planned path at design speed."""
    from kcs_guidance.paths import load_scenario
    from kcs_sim import constants as c

    return load_scenario(scenario).length_L * c.TIME_SCALE_S


if __name__ == '__main__':
    raise SystemExit(main())
