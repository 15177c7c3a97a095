"""A re-offered state 0 is answered again (headless graph tests).

The simulator offers state 0 again every tick until its controller answers. An answer
published before the simulator's command subscription matched is lost (the command stream
keeps no history), so a controller that ignored a repeat of a step it had answered left the
graph waiting at step 0 for ever (seen once under load: "simulator stopped at step 0").
The ILOS node publishes its status again and the PD and agent nodes their command again,
the same message, without stepping their controller a second time.
"""
from __future__ import annotations

import pytest

import roskit

pytestmark = pytest.mark.ros


def _answers_to_repeats(ros_node, nodes_output, n_repeats: int = 3):
    """Publish state 0 until a command comes, then ``n_repeats`` more times; the commands."""
    from kcs_interfaces.msg import RudderCommand, ShipState
    from kcs_common import messages as m
    from kcs_sim.model import initial_state
    from kcs_common.node_utils import QOS_STREAM

    commands = roskit.Collector(ros_node, RudderCommand, m.TOPIC_RUDDER, QOS_STREAM)
    pub = ros_node.create_publisher(ShipState, m.TOPIC_STATE, QOS_STREAM)
    state0 = m.ship_state_msg(initial_state(), step=0, time_s=0.0, rudder_command_rad=0.0,
                              controller='none')
    ex = ros_node.executor_
    assert roskit.wait_until(lambda: (pub.publish(state0), len(commands) > 0)[1], 90,
                             executor=ex, step_s=0.5), nodes_output()
    first = len(commands)
    for k in range(n_repeats):
        pub.publish(state0)
        assert roskit.wait_until(lambda: len(commands) > first + k, 30, executor=ex), \
            nodes_output()
    return commands.messages


def test_agent_answers_a_reoffered_state_0_with_the_same_command(node_process, ros_node):
    agent = node_process('kcs_drl_agent', 'agent')
    path = node_process('kcs_guidance', 'path', params={'scenario': 'quadrant_1',
                                                        'set_start': False})
    cmds = _answers_to_repeats(ros_node, lambda: agent.output() + path.output())
    assert len(cmds) >= 4 and {c.step for c in cmds} == {0}
    assert len({c.rudder_angle_rad for c in cmds}) == 1      # the controller stepped once
    assert agent.alive()


def test_ilos_and_pd_answer_a_reoffered_state_0_with_the_same_command(node_process, ros_node):
    path = node_process('kcs_guidance', 'path', params={'scenario': 'quadrant_1',
                                                        'set_start': False})
    ilos = node_process('kcs_guidance', 'ilos')
    pd = node_process('kcs_guidance', 'pd_controller')
    cmds = _answers_to_repeats(ros_node,
                               lambda: path.output() + ilos.output() + pd.output())
    assert len(cmds) >= 4 and {c.step for c in cmds} == {0}
    assert len({c.rudder_angle_rad for c in cmds}) == 1      # no second integration
    assert ilos.alive() and pd.alive()
