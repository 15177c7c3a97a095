"""How long `ros2 param get` takes to answer, with and without the front-end's daemon.

    source env.sh && ROS_DOMAIN_ID=<a free one> python tools/bench_introspection.py [--calls 10]

Starts a simulator (`ros2 run kcs_sim simulator`, real time, 20x), then times `ros2 param get`
as a user runs it (a fresh `ros2` process each call, wall time): for an unknown node
(`/nonexistent_node`) and a known one (`/simulator speed_up`), first without the daemon
(`--no-daemon`), then with it: the first call starts the daemon, the later ones ask it. The
time of `ros2 daemon status` (no DDS at all) shows what a `ros2` process costs to start.
Prints the figures and every wrong answer (an unknown node must say "Node not found", the
simulator must answer); nothing is asserted on time. Stops the daemon and the simulator.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from typing import List, Sequence, Tuple

from kcs_experiments.processes import NodeProcess, ros2_command

UNKNOWN = ('param', 'get', '/nonexistent_node', 'x')
KNOWN = ('param', 'get', '/simulator', 'speed_up')


def timed_call(args: Sequence[str]) -> Tuple[float, int, str]:
    """(wall seconds, exit code, stderr) of one `ros2 ARGS`."""
    t0 = time.monotonic()
    res = subprocess.run([ros2_command(), *args], capture_output=True, text=True, timeout=120)
    return time.monotonic() - t0, res.returncode, res.stderr.strip()


def series(args: Sequence[str], calls: int, unknown: bool) -> Tuple[List[float], int]:
    """Times of ``calls`` calls and how many answered wrongly."""
    times, wrong = [], 0
    for _ in range(calls):
        seconds, code, err = timed_call(args)
        times.append(seconds)
        ok = (code == 1 and err == 'Node not found') if unknown else code == 0
        wrong += not ok
    return times, wrong


def line(label: str, times: List[float], wrong: int) -> str:
    later = times[1:]
    return (f'{label:<34} first {times[0]:5.2f} s | later ({len(later)}) mean '
            f'{statistics.mean(later):5.2f} s, min {min(later):5.2f}, max {max(later):5.2f}, '
            f'median {statistics.median(later):5.2f} | wrong answers {wrong}/{len(times)}')


def wait_ready(deadline_s: float = 120.0) -> None:
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        if timed_call(('param', 'get', '--no-daemon', '/simulator', 'speed_up'))[1] == 0:
            return
    raise SystemExit('bench_introspection: the simulator did not come up')


def run(calls: int) -> None:
    stop = ('daemon', 'stop')
    floor = [timed_call(('daemon', 'status'))[0] for _ in range(calls)]
    print(line('`ros2 daemon status` (start-up)', floor, 0), flush=True)
    for label, args, unknown in (('unknown node, no daemon', UNKNOWN, True),
                                 ('known node, no daemon', KNOWN, False)):
        argv = args[:2] + ('--no-daemon',) + args[2:]
        print(line(label, *series(argv, calls, unknown)), flush=True)
    for label, args, unknown in (('unknown node, daemon', UNKNOWN, True),
                                 ('known node, daemon', KNOWN, False)):
        timed_call(stop)                       # the first call starts it
        print(line(label, *series(args, calls, unknown)), flush=True)
    timed_call(stop)


def main(argv: Sequence[str] = ()) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--calls', type=int, default=10, help='calls per series (>= 2)')
    args = parser.parse_args(argv)
    if args.calls < 2 or 'ROS_DOMAIN_ID' not in os.environ:
        print('bench_introspection: needs --calls >= 2 and ROS_DOMAIN_ID set (a free one)',
              file=sys.stderr)
        return 2
    print(f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, {os.cpu_count()} cores, load '
          f'{os.getloadavg()[0]:.2f}, ros2 = {ros2_command()}', flush=True)
    sim = NodeProcess('kcs_sim', 'simulator', params={'mode': 'realtime', 'speed_up': 20})
    try:
        wait_ready()
        run(args.calls)
    finally:
        timed_call(('daemon', 'stop'))
        sim.stop()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
