"""Node tests of `ros2 run kcs_drl_agent agent`."""
from __future__ import annotations

import math

import pytest

import roskit

pytestmark = pytest.mark.ros


def test_agent_graph_reaches_a_waypoint_and_equals_in_process(node_process, ros_node):
    from kcs_interfaces.msg import GuidanceStatus, RudderCommand, ShipState
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.paths import load_scenario
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY, QOS_STREAM

    sc = load_scenario('quadrant_1')
    # With history: every state from 0, also when this reader's side of the match is late.
    states = roskit.Collector(ros_node, ShipState, m.TOPIC_STATE, QOS_HISTORY)
    commands = roskit.Collector(ros_node, RudderCommand, m.TOPIC_RUDDER, QOS_STREAM)
    status = roskit.Collector(ros_node, GuidanceStatus, '/kcs/agent/status', QOS_HISTORY)
    procs = [node_process('kcs_guidance', 'path', params={'scenario': 'quadrant_1'}),
             node_process('kcs_drl_agent', 'agent', params={'use_sim_time': True}),
             # Step 0 waits for the agent and this test's state subscriber.
             node_process('kcs_sim', 'simulator', params={'controller': 'ddpg',
                                                          'wait_for_subscribers': 2})]
    done = roskit.wait_until(lambda: status.last is not None and status.last.finished, 90,
                             executor=ros_node.executor_)
    assert done, '\n'.join(p.output()[-800:] for p in procs)
    k_end = next(s.step for s in status.messages if s.finished)
    assert roskit.wait_until(lambda: any(s.step == k_end for s in states.messages), 10,
                             executor=ros_node.executor_)
    procs[-1].stop()
    assert all(cmd.source == 'ddpg' for cmd in commands.messages)
    assert all(abs(cmd.rudder_angle_rad) <= c.RUDDER_LIMIT_RAD + 1e-12
               for cmd in commands.messages)
    seq = roskit.states_until(states.messages, k_end)
    ref = run_closed_loop(sc, DDPGController.from_file())
    assert ref.termination == 'finished'
    x, y = roskit.assert_same_track(seq, ref)
    assert math.hypot(x[-1] - 10.0, y[-1] - 10.0) < 0.5
    _assert_status_is_the_controllers_errors(sc, seq, status.messages)


def _assert_status_is_the_controllers_errors(sc, seq, statuses):
    """Each /kcs/agent/status equals the errors of an in-process DDPGController fed the same
    states (cross-track, along-track, distance in m; chi_e; the segment course; the index)."""
    import numpy as np

    from kcs_drl_agent.controller import DDPGController
    from kcs_sim import constants as c
    from kcs_common import messages as m
    from kcs_sim.model import X, Y

    ctrl = DDPGController.from_file()
    by_step = {s.step: s for s in statuses}
    compared = 0
    for k, msg in enumerate(seq):
        state = m.state_nd_from_msg(msg)
        if k == 0:
            start = state.copy()
            start[X], start[Y] = sc.start_x_L, sc.start_y_L
            ctrl.reset(sc.waypoints_L, start)
        ctrl.act(state, 0.3)
        err, st = ctrl.last_errors, by_step.get(msg.step)
        if st is None:
            continue
        compared += 1
        np.testing.assert_allclose(
            [st.cross_track_error_m, st.along_track_m, st.distance_to_waypoint_m,
             st.course_error_rad, st.desired_heading_rad],
            [err.cross_track_error_L * c.L_M, err.along_track_L * c.L_M,
             err.distance_to_waypoint_L * c.L_M, err.course_error_rad, err.path_angle_rad],
            rtol=0, atol=1e-9)
        assert st.active_waypoint_index == err.active_index
    assert compared >= len(seq) - 1
    assert any(abs(s.cross_track_error_m) > 1.0 for s in statuses)   # not zeros


def test_agent_refuses_a_missing_weights_file(node_process, tmp_path):
    missing = tmp_path / 'nothing_here.json'
    proc = node_process('kcs_drl_agent', 'agent', params={'model': str(missing)})
    assert proc.wait_exit(60) == 2
    out = proc.output()
    assert "invalid parameter 'model'" in out and 'nothing_here' in out
    assert 'shipped: ddpg_paper' in out and 'sac_paper' in out, out


def test_agent_finds_a_shipped_policy_by_name(node_process):
    from kcs_drl_agent.controller import shipped_policies

    proc = node_process('kcs_drl_agent', 'agent', params={'model': 'sac_paper'})
    expected = f"DDPG policy from {shipped_policies()['sac_paper']}"
    assert roskit.wait_until(lambda: expected in proc.output(), 60), proc.output()
    assert proc.alive(), proc.output()


def test_agent_refuses_a_truncated_weights_file(node_process, tmp_path):
    from kcs_drl_agent.controller import default_policy_path

    shipped = default_policy_path()
    meta = tmp_path / 'cut.json'
    meta.write_text(shipped.read_text())
    weights = shipped.with_suffix('.safetensors').read_bytes()
    (tmp_path / 'cut.safetensors').write_bytes(weights[: len(weights) // 2])
    proc = node_process('kcs_drl_agent', 'agent', params={'model': str(meta)})
    assert proc.wait_exit(60) == 2
    out = proc.output()
    assert 'cut' in out and "invalid parameter 'model'" in out


def test_agent_gives_no_command_for_a_non_finite_state(node_process, ros_node):
    from kcs_interfaces.msg import RudderCommand, ShipState
    from kcs_common import messages as m
    from kcs_sim.model import initial_state
    from kcs_common.node_utils import QOS_STREAM

    commands = roskit.Collector(ros_node, RudderCommand, m.TOPIC_RUDDER, QOS_STREAM)
    agent = node_process('kcs_drl_agent', 'agent')
    # No simulator here: the path is published at once, without setting a start.
    path = node_process('kcs_guidance', 'path', params={'scenario': 'quadrant_1',
                                                        'set_start': False})
    pub = ros_node.create_publisher(ShipState, m.TOPIC_STATE, QOS_STREAM)
    good = m.ship_state_msg(initial_state(), step=0, time_s=0.0, rudder_command_rad=0.0,
                            controller='none')
    # Wait until the agent has the path and answers a valid state.
    ok = roskit.wait_until(lambda: (pub.publish(good), len(commands) > 0)[1], 60,
                           executor=ros_node.executor_, step_s=0.2)
    assert ok, agent.output() + path.output()
    bad = m.ship_state_msg(initial_state(), step=1, time_s=5.6, rudder_command_rad=0.0,
                           controller='none')
    bad.yaw_rate_radps = float('nan')
    pub.publish(bad)
    assert roskit.wait_until(lambda: 'non-finite' in agent.output(), 20,
                             executor=ros_node.executor_), agent.output()
    assert all(cmd.step != 1 for cmd in commands.messages)
    assert all(math.isfinite(cmd.rudder_angle_rad) for cmd in commands.messages)
    assert agent.alive()
