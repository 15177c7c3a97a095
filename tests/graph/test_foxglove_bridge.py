"""The live bridge in a running graph, seen by a Foxglove WebSocket client no one here wrote.

The client is `websockets` (pinned) speaking the SDK server's subprotocol; protobuf payloads
are decoded by `google.protobuf` from the schema the server advertises (tests/foxglove_client).
Everything stays on loopback (the bridge binds 127.0.0.1; DDS is LOCALHOST).
"""
from __future__ import annotations

import math
import re
import socket

import numpy as np
import pytest

import roskit
from bagkit import GAPS_S, START, read_all, write_bag

pytestmark = pytest.mark.ros
pytest.importorskip('foxglove')
pytest.importorskip('websockets')


def _bridge_url(proc, timeout_s: float = 60.0) -> str:
    found = {}

    def ready():
        hit = re.search(r'ws://(127\.0\.0\.1):(\d+)', proc.output())
        if hit:
            found['url'] = f'ws://{hit.group(1)}:{hit.group(2)}'
        return 'url' in found

    assert roskit.wait_until(ready, timeout_s), proc.output()
    return found['url']


def _start(node_process, tmp_path, max_steps: int):
    from kcs_guidance.paths import load_scenario
    from kcs_sim import constants as c

    scenario_file = tmp_path / 'short.yaml'
    scenario_file.write_text(roskit.SHORT_PATH_YAML)
    sc = load_scenario(scenario_file)
    bridge = node_process('kcs_foxglove', 'foxglove_bridge',
                          params={'port': 0, 'use_sim_time': True})
    url = _bridge_url(bridge)
    sim = {'initial_x_north_m': sc.start_x_L * c.L_M, 'initial_y_east_m': sc.start_y_L * c.L_M,
           'initial_heading_rad': sc.start_psi_rad, 'max_steps': max_steps,
           'at_path_end': 'continue',   # the short path ends before max_steps
           # ilos, pd, the bridge and the test's own state subscriber
           'wait_for_subscribers': 4}
    graph = [node_process('kcs_guidance', 'path', params={'scenario': str(scenario_file)}),
             node_process('kcs_guidance', 'ilos', params={'use_sim_time': True}),
             node_process('kcs_guidance', 'pd_controller', params={'use_sim_time': True})]
    return bridge, url, graph, sim


def test_client_receives_the_ship_pose_equal_to_odom_in_order_with_sim_time(
        node_process, ros_node, tmp_path):
    from kcs_interfaces.msg import ShipState
    from nav_msgs.msg import Odometry

    from foxglove_client import FoxgloveClient
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY, QOS_STREAM

    max_steps = 60
    bridge, url, graph, sim = _start(node_process, tmp_path, max_steps)
    assert url.startswith('ws://127.0.0.1:')
    assert 'loopback only' in bridge.output()
    client = FoxgloveClient(url)
    _assert_channels_and_subscribe(client)
    # A second client that vanishes mid-stream must disturb nothing.
    dropper = FoxgloveClient(url)
    assert dropper.wait_for_channel('/kcs/viz/pose', 30)
    dropper.subscribe('/kcs/viz/pose')

    odom = roskit.Collector(ros_node, Odometry, m.TOPIC_ODOM, QOS_STREAM)
    states = roskit.Collector(ros_node, ShipState, m.TOPIC_STATE, QOS_HISTORY)
    procs = graph + [node_process('kcs_sim', 'simulator', params=sim)]
    spin = ros_node.executor_
    assert roskit.wait_until(lambda: len(dropper.messages('/kcs/viz/pose')) >= 5, 90,
                             executor=spin), (dropper.errors, procs[-1].output()[-1500:])
    dropper.drop()
    assert roskit.wait_until(lambda: any(s.step == max_steps for s in states.messages), 120,
                             executor=spin), procs[-1].output()[-1500:]
    def poses_until_end():
        last = client.messages('/kcs/viz/pose')[-1:]
        return bool(last) and last[0][0] >= round(sim_end_s * 1e9) - 1000

    sim_end_s = max(m.stamp_to_seconds(s.header.stamp) for s in states.messages)
    assert roskit.wait_until(poses_until_end, 60, executor=spin), \
        (len(client.messages('/kcs/viz/pose')), client.errors)
    assert bridge.alive() and all(p.alive() for p in procs)

    poses = client.messages('/kcs/viz/pose')
    times, matched = _assert_poses_equal_odom(poses, odom.messages, max_steps)
    print(f'\nfoxglove client: {len(poses)} poses, {matched} matched /kcs/odom, '
          f't {times[0]:.1f}..{times[-1]:.1f} s sim time; '
          f'{len(client.messages("/kcs/viz/scene"))} scene updates, '
          f'{len(client.messages("/kcs/viz/series"))} series rows; '
          f'subprotocol {client.subprotocol}')
    # The graph ran on through the drop: every step, no miss.
    seq = roskit.states_until(states.messages, max_steps)
    assert [s.step for s in seq] == list(range(max_steps + 1))
    assert seq[-1].command_timeouts == 0
    _assert_series_carry_the_signed_error(client, spin)
    client.close()


def _assert_channels_and_subscribe(client) -> None:
    """The bridge advertises its four channels with their schemas; subscribe to three."""
    assert client.wait_for_channel('/kcs/viz/pose', 30), client.channels()
    channels = client.channels()
    for topic, schema in (('/kcs/viz/pose', 'foxglove.PoseInFrame'),
                          ('/kcs/viz/scene', 'foxglove.SceneUpdate'),
                          ('/kcs/viz/tf', 'foxglove.FrameTransforms'),
                          ('/kcs/viz/series', 'kcs.ShipSeries')):
        assert channels[topic]['schemaName'] == schema, channels
    assert 'time' in client.server_info.get('capabilities', [])
    for topic in ('/kcs/viz/pose', '/kcs/viz/scene', '/kcs/viz/series'):
        client.subscribe(topic)


def _assert_pose_equals(p, ref) -> None:
    """A foxglove PoseInFrame equals a geometry_msgs Pose (the quaternion up to its sign)."""
    assert p.frame_id == 'map'
    assert p.pose.position.x == pytest.approx(ref.position.x, abs=1e-6)
    assert p.pose.position.y == pytest.approx(ref.position.y, abs=1e-6)
    assert abs(p.pose.orientation.z * ref.orientation.z
               + p.pose.orientation.w * ref.orientation.w) == pytest.approx(1.0, abs=1e-9)


def _assert_poses_equal_odom(poses, odom_messages, max_steps: int) -> tuple:
    """Every pose the client got equals /kcs/odom of the same simulation time, in order.

    Returns (the poses' simulation times [s], how many had an odometry message to match)."""
    from kcs_common import messages as m
    from kcs_sim import constants as c

    odom_at = {m.stamp_to_seconds(o.header.stamp): o.pose.pose for o in odom_messages}
    times = []
    matched = 0
    for log_ns, p in poses:
        t = p.timestamp.seconds + p.timestamp.nanos * 1e-9
        assert log_ns == p.timestamp.seconds * 10**9 + p.timestamp.nanos   # logged at sim time
        times.append(t)
        ref = next((v for k, v in odom_at.items() if abs(k - t) < 1e-6), None)
        if ref is None:
            continue
        matched += 1
        _assert_pose_equals(p, ref)
    step_s = 0.3 * c.TIME_SCALE_S
    assert all(b > a for a, b in zip(times, times[1:])), 'poses out of order'
    assert times[-1] == pytest.approx(max_steps * step_s, rel=1e-6)   # simulation seconds
    assert matched >= len(poses) - 5, (matched, len(poses), len(odom_at))
    return times, matched


def _assert_series_carry_the_signed_error(client, spin) -> None:
    """The series carry the signed cross-track error of the ILOS status.

    The bridge's status subscription may match after its state subscription on a loaded
    machine (the rows before it carry no error); the status history then arrives, and the last
    step's row carries it."""
    def signed_rows():
        return [r for _, r in client.messages('/kcs/viz/series')
                if r.get('cross_track_error_m', 0.0) != 0.0]

    assert roskit.wait_until(lambda: bool(signed_rows()), 60, executor=spin), \
        client.messages('/kcs/viz/series')[-3:]
    assert all('heading_error_deg' in r for r in signed_rows())
    assert all(math.isfinite(r["heading_error_deg"]) for r in signed_rows())


def test_port_in_use_is_refused_at_start_with_the_port_named(node_process):
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as held:
        held.bind(('127.0.0.1', 0))
        held.listen(1)
        port = held.getsockname()[1]
        proc = node_process('kcs_foxglove', 'foxglove_bridge', params={'port': port})
        assert proc.wait_exit(60) == 2
    assert f'127.0.0.1:{port}' in proc.output() and "parameter 'port'" in proc.output()


def _moving_ship_bag(path):
    """A short recording as the recorder writes it: /clock, /kcs/state, /kcs/odom at irregular
    simulation times (bagkit.GAPS_S) of a ship turning while it sails, and the path."""
    from kcs_common import messages as m

    times_s = list(np.cumsum([0.0] + GAPS_S) + 100.0)   # the bag starts at 100 s sim time
    items = [('/kcs/path', m.waypoint_path_msg('line', (0.0, 0.0), [[10.0, 0.0], [20.0, 5.0]]),
              int(round(times_s[0] * 1e9)))]
    states = []
    for k, t in enumerate(times_s):
        s = np.array([1.0, 0.01, 0.002, 0.3 * k, 0.05 * k * k, -3.0 + 0.55 * k, 0.1])
        ns = int(round(t * 1e9))
        state = m.ship_state_msg(s, step=k, time_s=t, rudder_command_rad=0.1, controller='pd')
        states.append(state)
        items += [('/clock', m.clock_msg(t), ns), ('/kcs/state', state, ns),
                  ('/kcs/odom', m.odometry_msg(s, t), ns)]
    return write_bag(path, items), times_s, states


def _bag_messages(bag):
    """(topic, message) of a bag in bag-time order, as rosbags reads them back."""
    return [(topic, msg) for topic, _, _, msg in sorted(read_all(bag), key=lambda r: r[2])]


def _assert_scene_track_is(scene, bag_odom) -> None:
    """The scene's track is the replayed one (the path arrived latched)."""
    ids = {e.id for e in scene.entities}
    assert {'ship', 'track', 'path'} <= ids, ids
    track = next(e for e in scene.entities if e.id == 'track').lines[0].points
    assert np.array([(q.x, q.y) for q in track]) == pytest.approx(
        np.array([(r.position.x, r.position.y) for r in bag_odom]), abs=1e-6)


def test_replay_through_the_bridge_shows_the_recording_as_if_live(node_process, ros_node,
                                                                   tmp_path):
    """`ros2 run kcs_recording replay` with the bridge running: the client gets the bag's
    poses (equal to its /kcs/odom), in order, stamped and logged at the bag's sim times."""
    from nav_msgs.msg import Odometry

    from foxglove_client import FoxgloveClient
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_STREAM

    bag, times_s, states = _moving_ship_bag(tmp_path / 'bag')
    bridge = node_process('kcs_foxglove', 'foxglove_bridge',
                          params={'port': 0, 'use_sim_time': True})
    client = FoxgloveClient(_bridge_url(bridge))
    assert client.wait_for_channel('/kcs/viz/pose', 30), client.channels()
    client.subscribe('/kcs/viz/pose')
    client.subscribe('/kcs/viz/scene')
    # The replay also waits for a subscriber of /kcs/odom: the test's own.
    odom = roskit.Collector(ros_node, Odometry, m.TOPIC_ODOM, QOS_STREAM)
    rep = node_process('kcs_recording', 'replay', params={'bag': str(bag), 'rate': 10.0,
                                                          **START})
    last_ns = int(round(times_s[-1] * 1e9))
    spin = ros_node.executor_
    # Wait on what the client received (the replay plays in under a second and exits).
    assert roskit.wait_until(
        lambda: any(t == last_ns for t, _ in client.messages('/kcs/viz/pose')), 90,
        executor=spin), (client.errors, rep.output()[-1500:], bridge.output()[-1500:])
    assert rep.wait_exit(30) == 0, rep.output()
    assert 'starting without' not in rep.output(), rep.output()
    assert bridge.alive()

    poses = client.messages('/kcs/viz/pose')
    bag_odom = [msg.pose.pose for topic, msg in _bag_messages(bag) if topic == m.TOPIC_ODOM]
    # Every state of the bag, once, in order, logged and stamped at the bag's sim time.
    assert [t for t, _ in poses] == [int(round(t * 1e9)) for t in times_s]
    for (log_ns, p), ref, state in zip(poses, bag_odom, states):
        assert p.timestamp.seconds * 10**9 + p.timestamp.nanos == log_ns
        assert log_ns == state.header.stamp.sec * 10**9 + state.header.stamp.nanosec
        _assert_pose_equals(p, ref)
    # The replayed /kcs/odom is the bag's, and the test heard it: the same poses.
    assert roskit.wait_until(lambda: len(odom) == len(times_s), 30, executor=spin)
    assert [o.pose.pose.position.x for o in odom.messages] == \
        pytest.approx([r.position.x for r in bag_odom], abs=1e-9)
    # Foxglove's timeline follows the bag's /clock (the server's time messages).
    clock_ns = {int(round(t * 1e9)) for t in times_s}
    assert roskit.wait_until(lambda: last_ns in client.time_ns, 30, executor=spin), \
        client.time_ns[-5:]
    assert set(client.time_ns) <= clock_ns and client.time_ns == sorted(client.time_ns)
    _assert_scene_track_is(client.messages('/kcs/viz/scene')[-1][1], bag_odom)
    print(f'\nreplay through the bridge: {len(poses)} poses = the bag\'s {len(times_s)} '
          f'states, t {times_s[0]:.1f}..{times_s[-1]:.1f} s sim time; '
          f'{len(client.time_ns)} time messages')
    client.close()
