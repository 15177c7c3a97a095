"""DDS discovery under LOCALHOST: participants beyond slot 31 of a domain still meet, and a
service answers a client whose response reader is discovered late.

See docs/architecture.md, "DDS discovery": without the project's Fast DDS profile, two
participants that both hold a discovery slot >= 32 of their domain never match, and a service
drops its response when the client's response reader has not matched within 100 ms.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

import roskit

pytestmark = pytest.mark.ros

HOLD = '''
import sys, rclpy
from rclpy.context import Context
keep = []
for i in range(int(sys.argv[1])):
    c = Context(); rclpy.init(context=c)
    keep.append((c, rclpy.create_node(f'slot_holder_{i}', context=c,
                                      start_parameter_services=False)))
print('ready', flush=True)
sys.stdin.read()
'''


def test_profile_covers_every_slot_of_a_domain():
    import xml.etree.ElementTree as ET

    from kcs_experiments.processes import dds_environment, dds_profile_path

    env = dds_environment({})
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(dds_profile_path())
    assert dds_environment({'FASTRTPS_DEFAULT_PROFILES_FILE': '/mine.xml'})[
        'FASTRTPS_DEFAULT_PROFILES_FILE'] == '/mine.xml'          # the user's is kept
    ns = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
    ranges = [int(e.text) for e in ET.parse(dds_profile_path()).iter(ns + 'maxInitialPeersRange')]
    # Slot s of domain d listens on 7400 + 250 d + 10 + 2 s: below the next domain for s < 120.
    assert ranges and max(ranges) >= 120


SERVICE = '''
import rclpy
from std_srvs.srv import Trigger
rclpy.init()
node = rclpy.create_node('profile_probe', start_parameter_services=False)
node.create_service(Trigger, 'probe', lambda req, resp: resp)
client = node.create_client(Trigger, 'probe')
assert client.wait_for_service(timeout_sec=30.0)
future = client.call_async(Trigger.Request())
rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
print('answered', future.done(), flush=True)
rclpy.try_shutdown()
'''


def test_profile_gives_services_time_to_match_their_client():
    """The response writer waits for the client's response reader up to its reliability
    max_blocking_time (the "service" profile; 100 ms by default), and Fast DDS loads the file
    without a parse error: a file it cannot parse is dropped whole, the slot fix with it."""
    import xml.etree.ElementTree as ET

    from kcs_experiments.processes import dds_environment, dds_profile_path

    ns = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
    root = ET.parse(dds_profile_path()).getroot()
    service = [e for e in root.iter(ns + 'publisher') if e.get('profile_name') == 'service']
    assert len(service) == 1
    blocking = service[0].find(f'{ns}qos/{ns}reliability/{ns}max_blocking_time')
    wait_s = int(blocking.find(ns + 'sec').text) + int(blocking.find(ns + 'nanosec').text) * 1e-9
    assert wait_s >= 2.5          # above the slowest endpoint discovery measured here (2.3 s)
    out = subprocess.run([sys.executable, '-c', SERVICE], capture_output=True, text=True,
                         timeout=120, env=dds_environment(dict(os.environ)))
    assert out.returncode == 0 and 'answered True' in out.stdout, out.stdout + out.stderr
    assert 'XMLPARSER' not in out.stdout + out.stderr, out.stdout + out.stderr


def test_recorder_and_replay_beyond_slot_31_match(node_process, ros_node, tmp_path):
    from bagkit import START, recorder_recorded, state_bag

    holder = subprocess.Popen([sys.executable, '-c', HOLD, '31'], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        assert holder.stdout.readline().strip() == 'ready'
        # This process holds one slot, the holders 31 more: recorder and replay get 32 and up.
        bag, _ = state_bag(tmp_path / 'first')
        rec = node_process('kcs_recording', 'recorder',
                           params={'output': str(tmp_path / 'second')})
        rep = node_process('kcs_recording', 'replay', params={'bag': str(bag), 'rate': 50.0,
                                                              **START})
        assert recorder_recorded(ros_node, ['/kcs/state', '/clock', '/kcs/path'], 60), \
            rec.output() + rep.output()
        assert rep.wait_exit(60) == 0, rep.output()
        assert 'starting without' not in rep.output(), rep.output()
    finally:
        holder.stdin.close()
        holder.wait(30)


ACK_SUBSCRIBER = '''
import rclpy
from std_msgs.msg import String
from kcs_common.node_utils import QOS_STREAM
rclpy.init()
node = rclpy.create_node('ack_subscriber', start_parameter_services=False)
node.create_subscription(String, 'ack_probe', lambda msg: None, QOS_STREAM)
print('up', flush=True)
rclpy.spin(node)
'''


def test_profile_has_the_last_messages_acknowledged_within_a_close(ros_node):
    """A writer sends the heartbeat that its reliable readers acknowledge every 3 s by default,
    so the last messages were acknowledged only up to 3 s after they were sent (measured: 2.7
    to 3.0 s, another process reading): longer than the simulator's close waits at a Ctrl-C
    (CLOSE_ACK_TIMEOUT_S, 2 s), which then gave up. The profile's default data_writer sends it
    every 100 ms."""
    from rclpy.duration import Duration
    from std_msgs.msg import String

    from kcs_experiments.processes import dds_environment
    from kcs_common.node_utils import QOS_STREAM
    from kcs_sim.simulator_node import CLOSE_ACK_TIMEOUT_S

    sub = subprocess.Popen([sys.executable, '-c', ACK_SUBSCRIBER], stdout=subprocess.PIPE,
                           text=True, env=dds_environment(dict(os.environ)))
    try:
        assert sub.stdout.readline().strip() == 'up'
        pub = ros_node.create_publisher(String, 'ack_probe', QOS_STREAM)
        assert roskit.wait_until(lambda: pub.get_subscription_count() > 0, 30,
                                 executor=ros_node.executor_)
        acked = []
        for burst in (1, 50, 1):
            for i in range(burst):
                pub.publish(String(data=str(i)))
            acked.append(pub.wait_for_all_acked(Duration(seconds=CLOSE_ACK_TIMEOUT_S / 2)))
        assert acked == [True, True, True]
    finally:
        sub.kill()
        sub.wait()
