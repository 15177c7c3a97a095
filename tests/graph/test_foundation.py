"""The workspace itself: interfaces, the ros2 front-end, node processes over DDS on loopback."""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

import roskit

pytestmark = pytest.mark.ros


def _all_interfaces():
    from kcs_interfaces import msg, srv

    types = [getattr(msg, n) for n in ('ShipState', 'RudderCommand', 'Wind', 'GuidanceStatus',
                                       'WaypointPath')]
    types += [srv.Reset.Request, srv.Reset.Response]
    return types


def _fill(message, seed: int):
    """Give every field of ``message`` a distinctive non-default value; return the values."""
    rng = np.random.default_rng(seed)
    values = {}
    for name, kind in message.get_fields_and_field_types().items():
        if kind == 'std_msgs/Header':
            message.header.frame_id = 'ned'
            message.header.stamp.sec = int(rng.integers(1, 10**6))
            message.header.stamp.nanosec = int(rng.integers(1, 10**9))
            values[name] = (message.header.frame_id, message.header.stamp.sec,
                            message.header.stamp.nanosec)
            continue
        if kind == 'double':
            value = float(rng.normal() * 1e3)
        elif kind.startswith('sequence<double'):
            value = [float(v) for v in rng.normal(size=5) * 1e3]
        elif kind in ('uint64', 'uint32'):
            value = int(rng.integers(1, 2**31))
        elif kind == 'boolean':
            value = True
        elif kind == 'string':
            value = f'{name}-{seed}'
        else:
            raise AssertionError(f'test does not know how to fill {name}: {kind}')
        setattr(message, name, value)
        values[name] = value
    return values


@pytest.mark.parametrize('msg_type', _all_interfaces(), ids=lambda t: t.__name__)
def test_every_interface_round_trips_through_serialization(msg_type):
    from rclpy.serialization import deserialize_message, serialize_message

    original = msg_type()
    values = _fill(original, seed=len(msg_type.__name__))
    restored = deserialize_message(serialize_message(original), msg_type)
    assert restored == original
    for name, value in values.items():
        if name == 'header':
            got = (restored.header.frame_id, restored.header.stamp.sec,
                   restored.header.stamp.nanosec)
            assert got == value
        else:
            got = getattr(restored, name)
            if isinstance(value, list):
                assert list(got) == value
            else:
                assert got == value, name


def test_interface_fields_document_units_and_frames():
    """Every numeric field of the ship-facing messages names its unit in its name."""
    from kcs_interfaces.msg import GuidanceStatus, RudderCommand, ShipState, Wind

    units = ('_m', '_mps', '_rad', '_radps')
    for t in (ShipState, RudderCommand, Wind, GuidanceStatus):
        for name, kind in t.get_fields_and_field_types().items():
            if kind == 'double':
                assert name.endswith(units), f'{t.__name__}.{name} has no unit suffix'


def _ros2(*args, timeout=60, tries=1):
    """``ros2 ARGS``; with ``tries`` > 1 asked again while it answers 'Node not found'."""
    return roskit.ros2(*args, timeout_s=timeout, tries=tries)


def test_ros2_run_unknown_package_fails_like_the_real_command():
    res = _ros2('run', 'no_such_package_kcs', 'simulator')
    assert res.returncode != 0
    assert "Package 'no_such_package_kcs' not found" in res.stderr


def test_ros2_run_unknown_executable_fails():
    res = _ros2('run', 'kcs_sim', 'no_such_executable')
    assert res.returncode != 0
    assert 'No executable found' in res.stderr


def test_ros2_run_passes_exit_code_and_arguments_through():
    # Invalid start-up parameter: the node must end with a message naming it and exit 2.
    res = _ros2('run', 'kcs_sim', 'simulator', '--ros-args', '-p', 'mode:=warp')
    assert res.returncode == 2, res.stderr
    assert "invalid parameter 'mode'" in res.stderr


def test_ros2_param_set_changes_a_running_node(node_process, ros_node):
    from kcs_interfaces.msg import ShipState
    from kcs_common.messages import TOPIC_STATE
    from kcs_common.node_utils import QOS_STREAM

    states = roskit.Collector(ros_node, ShipState, TOPIC_STATE, QOS_STREAM)
    sim = node_process('kcs_sim', 'simulator', params={'controller': 'pd'})
    assert roskit.wait_until(lambda: len(states) > 0, 30, executor=ros_node.executor_), \
        sim.output()
    res = _ros2('param', 'get', '/simulator', 'controller', tries=5)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == 'String value is: pd'
    # An integer where a double is declared is taken as that double, as users type it.
    res = _ros2('param', 'set', '/simulator', 'speed_up', '20', tries=5)
    assert res.returncode == 0, res.stderr
    assert 'Set parameter successful' in res.stdout
    res = _ros2('param', 'get', '/simulator', 'speed_up', tries=5)
    assert res.stdout.strip() == 'Double value is: 20.0'
    # An invalid value at run time is refused with a reason and changes nothing.
    res = _ros2('param', 'set', '/simulator', 'on_timeout', 'panic', tries=5)
    assert res.returncode != 0
    assert "invalid parameter 'on_timeout'" in res.stderr
    res = _ros2('param', 'get', '/simulator', 'on_timeout', tries=5)
    assert res.stdout.strip() == 'String value is: hold'


def test_two_node_processes_exchange_messages_over_dds(node_process, ros_node):
    """The wind node's message reaches the simulator process (seen in its published state)."""
    from kcs_interfaces.msg import ShipState
    from kcs_common.messages import TOPIC_STATE
    from kcs_common.node_utils import QOS_STREAM

    states = roskit.Collector(ros_node, ShipState, TOPIC_STATE, QOS_STREAM)
    sim = node_process('kcs_sim', 'simulator', params={'mode': 'realtime', 'speed_up': 50.0})
    wind = node_process('kcs_sim', 'wind', params={'speed_mps': 7.5, 'from_direction_deg': 90.0,
                                                   'use_sim_time': True})
    ok = roskit.wait_until(lambda: states.last is not None and states.last.wind_speed_mps > 0,
                           30, executor=ros_node.executor_)
    assert ok, sim.output() + wind.output()
    assert states.last.wind_speed_mps == pytest.approx(7.5)
    assert states.last.wind_from_rad == pytest.approx(math.radians(90.0))


def test_stopped_node_leaves_no_process(node_process):
    sim = node_process('kcs_sim', 'simulator')
    pgid = sim.pid
    assert roskit.process_group_alive(pgid)
    code = sim.stop()
    assert code is not None
    assert not roskit.process_group_alive(pgid)


def test_node_processes_keep_dds_on_this_machine_in_the_session_domain(node_process):
    """What a started node really runs with (its /proc environment), not what we set here."""
    sim = node_process('kcs_sim', 'simulator')
    proc = Path(f'/proc/{sim.pid}')
    # The front-end execs the node's Python: read the environment of that final program
    # (during an exec the file reads empty).
    assert roskit.wait_until(lambda: b'kcs_sim/simulator' in (proc / 'cmdline').read_bytes()
                             and (proc / 'environ').read_bytes(), 30), sim.output()
    env = dict(item.split('=', 1) for item in
               (proc / 'environ').read_text().split('\0') if '=' in item)
    assert env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST'
    # The session's private domain (conftest), never the shared default 0.
    assert env.get('ROS_DOMAIN_ID') == os.environ['ROS_DOMAIN_ID'] != '0'
