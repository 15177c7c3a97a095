"""Ctrl-C soak: N times, a lockstep simulator driven by a fast controller gets a SIGINT.

Each time: `ros2 run kcs_sim simulator` starts, a controller in this process answers every state
at once (hundreds of steps a second, so that the signal lands while messages are being taken),
and after 200 steps the simulator gets SIGINT (then SIGTERM and SIGKILL, as `NodeProcess.stop`
escalates). A clean end is exit 0, the simulator's last line (its step count), and neither a
traceback nor an rcl error in its output.

    source tools/project_env.sh && python3 tools/ctrl_c_soak.py --runs 40 [--domain 78]

Prints one line per unclean end and a summary; exit 0 when every end was clean.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

BAD_MARKS = ('Traceback', 'Exception ignored', 'Failed to publish')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=40)
    parser.add_argument('--domain', type=int, default=78, help='ROS_DOMAIN_ID of its own')
    args = parser.parse_args(argv)
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from kcs_bringup.processes import NodeProcess
    from kcs_interfaces.msg import RudderCommand, ShipState
    from kcs_sim.messages import TOPIC_RUDDER, TOPIC_STATE
    from kcs_sim.node_utils import QOS_HISTORY, QOS_STREAM

    rclpy.init()
    node = rclpy.create_node('ctrl_c_soak')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    pub = node.create_publisher(RudderCommand, TOPIC_RUDDER, QOS_HISTORY)
    seen = [0]

    def answer(msg: ShipState) -> None:
        seen[0] += 1
        pub.publish(RudderCommand(header=msg.header, rudder_angle_rad=0.0, source='pd',
                                  step=msg.step))

    node.create_subscription(ShipState, TOPIC_STATE, answer, QOS_STREAM)
    unclean = 0
    with tempfile.TemporaryDirectory() as logs:
        for i in range(args.runs):
            seen[0] = 0
            sim = NodeProcess('kcs_sim', 'simulator', log_dir=logs, name=f'simulator_{i}')
            deadline = time.monotonic() + 60.0
            while seen[0] < 200 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            t0 = time.monotonic()
            code = sim.stop()
            out = sim.output()
            marks = [mark for mark in BAD_MARKS if mark in out]
            if code != 0 or marks or 'simulator stopped at step' not in out:
                unclean += 1
                print(f'run {i}: exit {code} in {time.monotonic() - t0:.2f} s, {marks}, after '
                      f'{seen[0]} states\n{out[-1500:]}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    print(f'{args.runs} Ctrl-Cs: {unclean} unclean ends', flush=True)
    return 0 if unclean == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
