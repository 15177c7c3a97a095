"""The path node's start-up with and without a simulator: what it says while it waits."""
from __future__ import annotations

import pytest

import roskit

pytestmark = pytest.mark.ros


def test_the_waiting_line_names_what_is_missing():
    from kcs_guidance.path_node import DISCOVERY_GRACE_S, waiting_line

    assert waiting_line('/simulator/reset', False, 0.2) is None        # still discovering
    assert 'start the simulator' in waiting_line('/simulator/reset', False, DISCOVERY_GRACE_S)
    seen = waiting_line('/simulator/reset', True, 0.2)
    assert '/simulator/reset is up' in seen and 'start the simulator' not in seen


def test_a_running_simulator_is_not_asked_to_be_started(node_process, ros_node):
    from kcs_interfaces.srv import Reset

    sim = node_process('kcs_sim', 'simulator')
    client = ros_node.create_client(Reset, '/simulator/reset')
    assert roskit.wait_until(client.service_is_ready, 60, executor=ros_node.executor_), \
        sim.output()
    path = node_process('kcs_guidance', 'path', params={'scenario': 'ellipse_calm'})
    assert roskit.wait_until(lambda: "ship set to the scenario's start" in path.output(), 60), \
        path.output() + sim.output()[-1500:]
    assert 'start the simulator' not in path.output(), path.output()


def test_without_a_simulator_the_path_node_says_to_start_one(node_process):
    path = node_process('kcs_guidance', 'path', params={'scenario': 'ellipse_calm'})
    assert roskit.wait_until(
        lambda: 'no /simulator/reset yet: start the simulator' in path.output(), 60), \
        path.output()
    assert path.alive() and "path 'ellipse" not in path.output()
