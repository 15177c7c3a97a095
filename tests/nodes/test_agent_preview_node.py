"""Node test: the agent node with a preview policy commands what the controller class does."""
from __future__ import annotations

import pytest

import roskit

pytestmark = pytest.mark.ros


def _preview_policy(tmp_path):
    """A random preview actor saved as a policy file (the metadata a training run writes)."""
    import torch

    from kcs_drl_agent.observation import ObservationSpec, preview_names
    from kcs_drl_agent.policy import Actor, save_policy

    names = preview_names((0.5, 2.0, 5.0, 10.0))
    spec = ObservationSpec(scale=(2.0,) * len(names), names=names, kind='preview')
    torch.manual_seed(7)
    actor = Actor(spec.size, (16, 16))
    _, meta = save_policy(actor, tmp_path / 'preview_random',
                          {'observation': spec.to_dict(),
                           'controller': {'switch_radius_L': 1.0, 'final_radius_L': 0.5}})
    return meta


def test_agent_node_with_a_preview_policy_equals_the_controller(node_process, ros_node,
                                                               tmp_path):
    from kcs_interfaces.msg import RudderCommand, ShipState
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.paths import load_scenario
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY
    from kcs_sim.model import X, Y

    meta = _preview_policy(tmp_path)
    sc = load_scenario('quadrant_1')
    states = roskit.Collector(ros_node, ShipState, m.TOPIC_STATE, QOS_HISTORY)
    commands = roskit.Collector(ros_node, RudderCommand, m.TOPIC_RUDDER, QOS_HISTORY)
    procs = [node_process('kcs_guidance', 'path', params={'scenario': 'quadrant_1'}),
             node_process('kcs_drl_agent', 'agent', params={'use_sim_time': True,
                                                            'model': str(meta)}),
             node_process('kcs_sim', 'simulator', params={'controller': 'ddpg',
                                                          'wait_for_subscribers': 2})]
    last = 40
    done = roskit.wait_until(lambda: any(c.step >= last for c in commands.messages), 90,
                             executor=ros_node.executor_)
    assert done, '\n'.join(p.output()[-800:] for p in procs)
    procs[-1].stop()
    by_step = {c.step: c.rudder_angle_rad for c in commands.messages}
    ctrl = DDPGController.from_file(meta)
    assert ctrl.spec.kind == 'preview'
    for k, msg in enumerate(roskit.states_until(states.messages, last)):
        state = m.state_nd_from_msg(msg)
        if k == 0:
            start = state.copy()
            start[X], start[Y] = sc.start_x_L, sc.start_y_L
            ctrl.reset(sc.waypoints_L, start)
        assert ctrl.act(state, 0.3) == pytest.approx(by_step[msg.step], abs=1e-6), k
    assert len({round(v, 6) for v in by_step.values()}) > 10       # the commands vary
