"""DDS discovery under LOCALHOST: participants beyond slot 31 of a domain still meet.

See docs/architecture.md, "DDS discovery": without the project's Fast DDS profile, two
participants that both hold a discovery slot >= 32 of their domain never match.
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

    from kcs_bringup.processes import dds_environment, dds_profile_path

    env = dds_environment({})
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(dds_profile_path())
    assert dds_environment({'FASTRTPS_DEFAULT_PROFILES_FILE': '/mine.xml'})[
        'FASTRTPS_DEFAULT_PROFILES_FILE'] == '/mine.xml'          # the user's is kept
    ns = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
    ranges = [int(e.text) for e in ET.parse(dds_profile_path()).iter(ns + 'maxInitialPeersRange')]
    # Slot s of domain d listens on 7400 + 250 d + 10 + 2 s: below the next domain for s < 120.
    assert ranges and max(ranges) >= 120


def test_recorder_and_replay_beyond_slot_31_match(node_process, ros_node, tmp_path):
    from test_recorder import recorder_recorded
    from test_replay import START, state_bag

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
