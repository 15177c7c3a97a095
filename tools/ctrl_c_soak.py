"""Ctrl-C soak: N times, a lockstep simulator driven by a fast controller gets a SIGINT.

Each time: `ros2 run kcs_sim simulator` starts, a controller in this process answers every state
at once (hundreds of steps a second, so that the signal lands while messages are being taken),
and after 200 steps the simulator gets SIGINT (then SIGTERM and SIGKILL, as `NodeProcess.stop`
escalates). A clean end is exit 0, the simulator's last line (its step count), and neither a
traceback nor an rcl error in its output.

    source tools/project_env.sh && python3 tools/ctrl_c_soak.py --runs 40 [--domain 78]

``--at-start``: instead, each simulator gets its SIGINT at a random moment of its first
``--window`` seconds (importing, loading the compiled model, starting rclpy), with no
controller; a clean end is one within 2 s of the signal, by any exit code (a KeyboardInterrupt
during an import ends Python with its traceback and -2, as any Python program): an unclean one
is a Ctrl-C the node did not obey, so that only the SIGTERM 10 s later ended it.

    source tools/project_env.sh && python3 tools/ctrl_c_soak.py --at-start --runs 60

``--with-recorder``: a recorder records each run (the run starts once the recorder's ``~/status``
shows the simulator's publisher matched, as run_scenario waits), and gets its own SIGINT after
the simulator ended (as the README's interactive run stops its nodes, the recorder last); a clean
end also needs the bag's last /kcs/state to be the simulator's last (the step of its last
line): no state it published is lost.

    source tools/project_env.sh && python3 tools/ctrl_c_soak.py --with-recorder --runs 30

Prints one line per unclean end and a summary; exit 0 when every end was clean.
"""
from __future__ import annotations

import argparse
import os
import random
import signal
import sys
import tempfile
import time

# The last also means a state could have been lost: every subscriber of the soak is alive.
BAD_MARKS = ('Traceback', 'Exception ignored', 'Failed to publish',
             'not every subscriber acknowledged')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=40)
    parser.add_argument('--domain', type=int, default=78, help='ROS_DOMAIN_ID of its own')
    parser.add_argument('--at-start', action='store_true',
                        help='SIGINT at a random moment of the start, no controller')
    parser.add_argument('--window', type=float, default=1.5,
                        help='--at-start: the signal comes within this many seconds [s]')
    parser.add_argument('--seed', type=int, default=0, help='--at-start: of the moments')
    parser.add_argument('--with-recorder', action='store_true',
                        help='record each run; its bag must hold the last state published')
    args = parser.parse_args(argv)
    # Started as a background job of a script, this process and every node it starts would
    # ignore SIGINT until a handler is in place; a handler of Python's is reset by exec, so
    # the nodes start as from a terminal.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    # A SIGTERM (a `timeout` around the soak) ends it as a Ctrl-C does: the nodes it started
    # are stopped, not left running, and no rclpy handler shuts its context down under it.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from kcs_experiments.processes import stop_all

    try:
        with tempfile.TemporaryDirectory() as logs:
            unclean = (_soak_start(args, logs) if args.at_start else _soak_running(args, logs))
    except KeyboardInterrupt:
        print(f'interrupted; stopped {stop_all() or "no node"}', flush=True)
        return 130
    what = 'Ctrl-Cs during the start' if args.at_start else 'Ctrl-Cs'
    print(f'{args.runs} {what}: {unclean} unclean ends', flush=True)
    return 0 if unclean == 0 else 1


def _soak_running(args, logs: str) -> int:
    """A simulator driven at full speed, SIGINT after 200 steps; the number of unclean ends."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.executors import SingleThreadedExecutor

    from kcs_experiments.processes import NodeProcess
    from kcs_interfaces.msg import RudderCommand, ShipState
    from kcs_common.messages import TOPIC_RUDDER, TOPIC_STATE
    from kcs_common.node_utils import QOS_HISTORY, QOS_STREAM

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('ctrl_c_soak')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    pub = node.create_publisher(RudderCommand, TOPIC_RUDDER, QOS_HISTORY)
    seen, hold = [0], [False]

    def answer(msg: ShipState) -> None:
        if hold[0]:
            return          # step 0 is re-offered until answered
        seen[0] += 1
        pub.publish(RudderCommand(header=msg.header, rudder_angle_rad=0.0, source='pd',
                                  step=msg.step))

    node.create_subscription(ShipState, TOPIC_STATE, answer, QOS_STREAM)
    unclean = 0
    for i in range(args.runs):
        seen[0] = 0
        recorder = _start_recorder(f'{logs}/bag_{i}', logs, i) if args.with_recorder else None
        sim = NodeProcess('kcs_sim', 'simulator', log_dir=logs, name=f'simulator_{i}')
        if recorder:
            # As run_scenario does: no step until the recorder's side of the match is up.
            hold[0] = True
            _wait_recorder_matched(node, executor)
            hold[0] = False
        deadline = time.monotonic() + 60.0
        while seen[0] < 200 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        t0 = time.monotonic()
        code = sim.stop()
        out = sim.output()
        marks = [mark for mark in BAD_MARKS if mark in out]
        lost = _states_lost(recorder, f'{logs}/bag_{i}', out) if recorder else ''
        if code != 0 or marks or 'simulator stopped at step' not in out or lost:
            unclean += 1
            print(f'run {i}: exit {code} in {time.monotonic() - t0:.2f} s, {marks}, after '
                  f'{seen[0]} states {lost}\n{out[-1500:]}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return unclean


def _start_recorder(bag: str, logs: str, i: int):
    """A recorder of /kcs/state into ``bag``, once its subscription is up (its log says so)."""
    from kcs_experiments.processes import NodeProcess

    recorder = NodeProcess('kcs_recording', 'recorder', params={'output': bag}, log_dir=logs,
                           name=f'recorder_{i}')
    deadline = time.monotonic() + 60.0
    while 'recording' not in recorder.output() and time.monotonic() < deadline:
        time.sleep(0.05)
    return recorder


def _wait_recorder_matched(node, executor, timeout_s: float = 60.0) -> None:
    """Until the recorder's ~/status has a publisher matched on /kcs/state."""
    import json

    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, '/recorder/status')
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if client.service_is_ready():
            future = client.call_async(Trigger.Request())
            while not future.done() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            topics = json.loads(future.result().message)['topics'] if future.done() else {}
            if topics.get('/kcs/state', {}).get('publishers', 0) > 0:
                break
        executor.spin_once(timeout_sec=0.1)
    node.destroy_client(client)


def _states_lost(recorder, bag: str, sim_output: str) -> str:
    """Stop the recorder; '' when its bag's last state is the simulator's last, else why."""
    from kcs_recording.bag_io import BagError, read_run

    code = recorder.stop()
    if code != 0:
        return f'recorder exit {code}: {recorder.output()[-500:]}'
    line = [ln for ln in sim_output.splitlines() if 'simulator stopped at step' in ln]
    if not line:
        return 'no last line of the simulator'
    last = int(line[-1].split('simulator stopped at step')[1].split()[0])
    try:
        steps = read_run(bag).state.step
    except BagError as exc:
        return f'{exc}\n{recorder.output()[-800:]}'
    if len(steps) == 0 or int(steps[-1]) != last:
        return f'bag ends at step {int(steps[-1]) if len(steps) else None}, published {last}'
    return ''


def _soak_start(args, logs: str) -> int:
    """SIGINT at a random moment of each start; the number not ended within 2 s of it."""
    from kcs_experiments.processes import NodeProcess

    moments = random.Random(args.seed)
    unclean = 0
    for i in range(args.runs):
        delay_s = moments.uniform(0.0, args.window)
        sim = NodeProcess('kcs_sim', 'simulator', log_dir=logs, name=f'simulator_{i}')
        time.sleep(delay_s)
        t0 = time.monotonic()
        os.killpg(sim.pid, signal.SIGINT)
        code = sim.wait_exit(2.0)
        if code is None:
            unclean += 1
            code = sim.stop()
            print(f'run {i}: SIGINT {delay_s:.2f} s after the start not obeyed; exit {code} '
                  f'{time.monotonic() - t0:.1f} s later\n{sim.output()[-1500:]}', flush=True)
        else:
            sim.stop()
    return unclean


if __name__ == '__main__':
    sys.exit(main())
