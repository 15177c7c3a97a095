"""Soak: N consecutive recorded `run_scenario` runs with retries disabled (--attempts 1).

For each run: its end reason (a stall is any run that did not finish), and the recording
checked against the simulator's own step count (run.yaml `steps`, from the simulator's log):
the bag must hold every state 0..steps exactly once as a distinct step, with no gap, and a
/clock tick at the time of every step after step 0.

    python3 tools/soak.py --runs 100 --out /tmp/soak [--minutes 15]

Prints one line per run and a summary (JSON in OUT/soak.json). Stops starting runs once
--minutes have passed. Exit 0 when every run finished with a complete recording.
"""
from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from kcs_common.results import publish

CASES = [('quadrant_1', 'pd'), ('quadrant_2', 'ddpg'), ('quadrant_3', 'pd'),
         ('quadrant_4', 'ddpg')]


def check_run(bag: Path) -> dict:
    """The run's summary plus the recording check (states in the bag vs simulator steps)."""
    from kcs_recording import bag_io
    from kcs_common import messages as m

    summary = yaml.safe_load((bag / 'run.yaml').read_text())
    steps = int(summary['steps'])
    run = bag_io.read_run(bag)
    recorded = np.unique(run.state.step)
    expected = np.arange(steps + 1)
    missing = np.setdiff1d(expected, recorded)
    # One /clock tick per step after step 0, at the step's time.
    ticks_s = np.array([bag_io.cdr_time_ns(data) * 1e-9
                        for _, _, _, data in bag_io.iter_raw(bag, [m.TOPIC_CLOCK])])
    lost_ticks = int(sum(not np.any(np.abs(ticks_s - t) < 1e-6)
                         for t in np.unique(run.state.time_s[run.state.step > 0])))
    return {'end_reason': summary['end_reason'], 'steps': steps,
            'states_recorded': int(len(recorded)), 'state_messages': int(len(run.state.step)),
            'lost_states': int(len(missing)), 'first_lost': missing[:5].tolist(),
            'lost_clock_ticks': lost_ticks, 'wall_time_s': summary['wall_time_s']}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=100)
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('--minutes', type=float, default=1e9)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t0, results = time.monotonic(), []
    for i in range(args.runs):
        if time.monotonic() - t0 > 60.0 * args.minutes:
            break
        scenario, controller = CASES[i % len(CASES)]
        bag = args.out / f'run{i:03d}_{scenario}_{controller}'
        proc = subprocess.run(['ros2', 'run', 'kcs_experiments', 'run_scenario', '--scenario',
                               scenario, '--controller', controller, '--out', str(bag),
                               '--attempts', '1'], capture_output=True, text=True)
        try:
            res = check_run(bag)
        except Exception as exc:   # no run.yaml, unreadable bag: count it as a failure
            res = {'end_reason': f'error: {exc}'[:300], 'lost_states': None,
                   'stderr': proc.stderr[-500:]}
        res.update(run=i, scenario=scenario, controller=controller, exit=proc.returncode)
        results.append(res)
        print(json.dumps(res), flush=True)
    stalls = sum(1 for r in results if r['end_reason'] != 'finished')
    lost = sum(r['lost_states'] or 0 for r in results)
    broken = sum(1 for r in results if r['lost_states'] is None)
    lost_ticks = sum(r.get('lost_clock_ticks') or 0 for r in results)
    summary = {'runs': len(results), 'not_finished': stalls, 'lost_states': lost,
               'lost_clock_ticks': lost_ticks, 'unreadable': broken,
               'minutes': (time.monotonic() - t0) / 60.0}
    (args.out / 'soak.json').write_text(json.dumps({'summary': summary, 'runs': results},
                                                   indent=1))
    print('SUMMARY', json.dumps(summary), flush=True)
    args_typed = sys.argv[1:] if argv is None else argv
    publish('soak', summary, shlex.join(['python3', 'tools/soak.py', *args_typed]))
    return 0 if stalls == 0 and lost == 0 and lost_ticks == 0 and broken == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
