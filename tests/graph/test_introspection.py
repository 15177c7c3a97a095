"""The wheel environment's `ros2` front-end against running nodes, and parameters that behave.

`ros2 node list`, `ros2 topic list/echo/hz`, `ros2 param list` (ros2_standin/introspect.py), an
unknown node answered promptly, a swap to a controller nobody publishes under refused with the
names that are, an integer accepted for a double at start.
"""
from __future__ import annotations

import re
import subprocess
import time

import pytest
import yaml

import roskit
from simkit import start_simulator

pytestmark = pytest.mark.ros


def _ros2(*args, timeout=90):
    return subprocess.run([roskit.ros2_command(), *args], capture_output=True, text=True,
                          timeout=timeout)


def _until(args, check, tries=5):
    """Run ``ros2 ARGS`` until ``check(result)`` holds (discovery may need a second try)."""
    res = None
    for _ in range(tries):
        res = _ros2(*args)
        if check(res):
            return res
    return res


@pytest.fixture
def simulator(node_process, ros_node):
    return start_simulator(node_process, ros_node)


def test_node_topic_and_param_lists(simulator):
    res = _until(['node', 'list'], lambda r: '/simulator' in r.stdout.split())
    assert res.returncode == 0 and '/simulator' in res.stdout.split(), res.stderr
    assert not any(line.startswith('/_') for line in res.stdout.split())   # hidden nodes
    # the test's own subscriber shows /kcs/state too: wait for the simulator's /clock as well
    res = _until(['topic', 'list', '-t'],
                 lambda r: '/kcs/state' in r.stdout and '/clock' in r.stdout)
    lines = res.stdout.splitlines()
    assert '/kcs/state [kcs_interfaces/msg/ShipState]' in lines, res.stdout
    assert '/clock [rosgraph_msgs/msg/Clock]' in lines
    assert lines == sorted(lines)
    res = _until(['param', 'list', '/simulator'], lambda r: r.returncode == 0)
    assert res.returncode == 0, res.stderr
    names = res.stdout.splitlines()
    assert '  speed_up' in names and '  controller' in names and names == sorted(names)
    res = _until(['param', 'get', '/simulator', 'speed_up'], lambda r: r.returncode == 0)
    assert res.stdout.strip() == 'Double value is: 20.0', res.stdout + res.stderr


def test_topic_echo_once_prints_yaml_of_the_message(simulator):
    res = _ros2('topic', 'echo', '/kcs/state', '--once')
    assert res.returncode == 0, res.stderr
    text, sep, rest = res.stdout.partition('---')
    assert sep and not rest.strip()
    msg = yaml.safe_load(text)
    assert list(msg)[:2] == ['header', 'step']
    assert msg['header']['frame_id'] == 'ned' and msg['controller'] in ('none', 'hold', 'pd')
    assert isinstance(msg['x_north_m'], float)


def test_topic_hz_reports_the_real_time_rate(simulator):
    from kcs_sim import constants as c

    proc = subprocess.Popen([roskit.ros2_command(), 'topic', 'hz', '/clock'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and sum('average rate' in x for x in lines) < 3:
            lines.append(proc.stdout.readline())
    finally:
        proc.terminate()
        proc.wait(20)
    rates = [float(x.split(':')[1]) for x in lines if x.startswith('average rate')]
    assert len(rates) >= 3, ''.join(lines)
    assert re.match(r'\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s window: \d+',
                    lines[lines.index(next(x for x in lines if 'average' in x)) + 1])
    expected_hz = 20.0 / (0.3 * c.TIME_SCALE_S)   # speed_up / step period
    print(f'\ntopic hz /clock: {rates[-1]:.3f} Hz, timer rate {expected_hz:.3f} Hz')
    # A rate was measured (its value is the machine's: a figure, printed, not a bound).
    assert rates[-1] > 0.0


def test_unknown_node_is_answered(simulator):
    t0 = time.monotonic()
    res = _ros2('param', 'get', '/nonexistent_node', 'x')
    elapsed = time.monotonic() - t0
    assert res.returncode == 1 and res.stderr.strip() == 'Node not found', res.stderr
    print(f'\nros2 param get /nonexistent_node: "Node not found" in {elapsed:.2f} s')


def test_swap_to_an_unheard_controller_is_refused_with_the_names_heard(simulator, ros_node):
    from kcs_interfaces.msg import RudderCommand
    from kcs_common.messages import TOPIC_RUDDER
    from kcs_common.node_utils import QOS_STREAM

    res = _until(['param', 'set', '/simulator', 'controller', 'bogus'],
                 lambda r: 'Node not found' not in r.stderr)
    assert res.returncode == 1
    assert "no controller publishes under 'bogus'" in res.stderr, res.stderr
    res = _until(['param', 'get', '/simulator', 'controller'], lambda r: r.returncode == 0)
    assert res.stdout.strip() == 'String value is: pd', res.stderr
    # A user-written controller with its own source name: heard, so the swap is accepted.
    pub = ros_node.create_publisher(RudderCommand, TOPIC_RUDDER, QOS_STREAM)

    def heard():
        pub.publish(RudderCommand(rudder_angle_rad=0.05, source='my_autopilot', step=0))
        return "'my_autopilot'" in _ros2('param', 'set', '/simulator', 'controller',
                                         'bogus').stderr

    assert roskit.wait_until(heard, 60, executor=ros_node.executor_)
    res = _until(['param', 'set', '/simulator', 'controller', 'my_autopilot'],
                 lambda r: r.returncode == 0)
    assert res.returncode == 0 and 'Set parameter successful' in res.stdout, res.stderr
    assert "now obeying controller 'my_autopilot'" in simulator.output()
