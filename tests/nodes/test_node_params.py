"""Parameters of the nodes, in process (no DDS discovery involved): `param set` applies or is
refused, ranges reach `param describe`, unknown overrides are warned about."""
from __future__ import annotations

import math

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def default_context(request):
    """rclpy's default context, with the command-line arguments a test gives by marker."""
    import rclpy

    marker = request.node.get_closest_marker('ros_args')
    rclpy.init(args=['--ros-args', *marker.args] if marker else None)
    try:
        yield
    finally:
        rclpy.try_shutdown()


def _set(node, name, value):
    from rclpy.parameter import Parameter

    return node.set_parameters([Parameter(name, value=value)])[0]


def _path_and_state(node):
    from kcs_guidance.paths import load_scenario
    from kcs_common import messages as m
    from kcs_sim.model import initial_state

    sc = load_scenario('quadrant_1')
    node._on_path(m.waypoint_path_msg(sc.name, (sc.start_x_L, sc.start_y_L), sc.waypoints_L))
    state = initial_state(u_nd=1.0, x_L=sc.start_x_L + 0.3, y_L=sc.start_y_L - 0.4)
    return lambda k: m.ship_state_msg(state, step=k, time_s=5.6 * k, rudder_command_rad=0.0,
                                      controller='pd')


def test_ilos_param_set_applies_the_new_lookahead(default_context):
    from dataclasses import replace

    from kcs_guidance.controllers import ILOSGuidance, PDILOSConfig
    from kcs_guidance.ilos_node import ILOSNode
    from kcs_guidance.paths import load_scenario
    from kcs_common import messages as m

    node = ILOSNode()
    try:
        out = []
        node.pub.publish = out.append
        state = _path_and_state(node)
        node._on_state(state(0))
        assert _set(node, 'lookahead_L', 5.0).successful
        node._on_state(state(1))
        # the same in process: ILOSGuidance, retuned between the two steps
        sc = load_scenario('quadrant_1')
        ref = ILOSGuidance(PDILOSConfig())
        ref.reset(sc.waypoints_L, (sc.start_x_L, sc.start_y_L))
        from kcs_sim.constants import TIME_SCALE_S
        dt = node._p['control_period_s'] / TIME_SCALE_S
        first = ref.update(m.state_nd_from_msg(state(0)), dt)
        ref.retune(replace(PDILOSConfig(), lookahead_L=5.0))
        second = ref.update(m.state_nd_from_msg(state(1)), dt)
        assert out[0].desired_heading_rad == pytest.approx(first.desired_heading_rad, abs=1e-12)
        assert out[1].desired_heading_rad == pytest.approx(second.desired_heading_rad,
                                                           abs=1e-12)
        assert abs(out[1].desired_heading_rad - out[0].desired_heading_rad) > 1e-3
        for bad in (float('nan'), -1.0, 0.0, 1e300):
            assert not _set(node, 'lookahead_L', bad).successful, bad
        assert node.guidance.ilos.lookahead_L == 5.0
        refused = _set(node, 'switch_radius_L', 3.0)
        assert not refused.successful and 'read-only' in refused.reason
        rng = node.describe_parameter('lookahead_L').floating_point_range
        assert rng and (rng[0].from_value, rng[0].to_value) == (0.1, 100.0)
    finally:
        node.destroy_node()


@pytest.mark.ros_args('-p', 'policy:=elsewhere.json')
def test_agent_decision_period_is_read_only_and_a_misspelt_override_named(
        default_context):
    from kcs_drl_agent.agent_node import AgentNode
    from kcs_common.node_utils import unknown_overrides

    node = AgentNode()
    try:
        assert unknown_overrides(node) == ['policy']
        for bad in (float('nan'), -1.0, 0.0, 1e300, math.inf, 4):
            # read-only: the shipped (absolute) policy does not use it, so a change would
            # change nothing (tests/nodes/test_param_changes.py)
            refused = _set(node, 'decision_period_s', bad)
            assert not refused.successful and 'read-only' in refused.reason, bad
        assert node._p['decision_period_s'] == pytest.approx(0.3 * 18.6, rel=0.01)
        assert not _set(node, 'model', 'x.json').successful    # read-only
        rng = node.describe_parameter('decision_period_s').floating_point_range
        assert rng and rng[0].to_value == 600.0
    finally:
        node.destroy_node()


def test_agent_status_carries_the_controllers_errors(default_context):
    from kcs_drl_agent.agent_node import AgentNode
    from kcs_sim import constants as c

    node = AgentNode()
    try:
        status = []
        node.pub.publish = lambda msg: None
        node.pub_status.publish = status.append
        state = _path_and_state(node)
        node._on_state(state(0))
        err = node.controller.last_errors
        assert err is not None and math.isfinite(err.course_error_rad)
        st = status[0]
        assert st.cross_track_error_m == pytest.approx(err.cross_track_error_L * c.L_M, abs=1e-9)
        assert abs(st.cross_track_error_m) > 1.0
        assert st.course_error_rad == pytest.approx(err.course_error_rad, abs=1e-12)
        assert st.desired_heading_rad == pytest.approx(err.path_angle_rad, abs=1e-12)
        assert st.distance_to_waypoint_m == pytest.approx(err.distance_to_waypoint_L * c.L_M)
    finally:
        node.destroy_node()


def test_simulator_publish_odom_false_stops_odometry(default_context):
    from kcs_sim.simulator_node import SimulatorNode

    node = SimulatorNode()
    try:
        sent = []
        node.pub_odom.publish = sent.append
        node._publish()
        assert len(sent) == 1
        assert _set(node, 'publish_odom', False).successful
        assert node.pub_odom is None
        node._publish()
        assert len(sent) == 1
        assert _set(node, 'publish_odom', True).successful and node.pub_odom is not None
    finally:
        node.destroy_node()


@pytest.mark.ros_args('-p', 'finished_topic:=bad#topic')
def test_simulator_refuses_a_bad_finished_topic(default_context):
    from kcs_common.node_utils import StartupError
    from kcs_sim.simulator_node import SimulatorNode

    with pytest.raises(StartupError) as info:
        SimulatorNode()
    assert "'finished_topic'" in str(info.value) and 'bad#topic' in str(info.value)


def test_a_quoted_bad_value_is_bounded():
    from kcs_common.node_utils import ParamSpec, check_value

    problem = check_value(ParamSpec('x', 'a', 'x', choices=['a', 'b']), 'z' * 100000)
    assert problem is not None and len(problem) < 400


@pytest.mark.ros_args('-p', 'fault_latency_steps:=1', '-p', 'fault_freeze_at_step:=3',
                      '-p', 'hold_limit_steps:=1')
def test_simulator_fault_parameters_delay_freeze_and_then_go_amidships(default_context):
    """The node's fault stage in lockstep (docs/faults.md): the answer to state k reaches the
    ship at k + 1; from step 3 nothing arrives: one step held, then amidships, said in the
    state's controller field and counted in command_timeouts."""
    from kcs_interfaces.msg import RudderCommand

    from kcs_sim.simulator_node import SimulatorNode

    node = SimulatorNode()
    try:
        states = []
        node.pub_state.publish = states.append
        for k in range(6):
            node._on_command(RudderCommand(source='pd', rudder_angle_rad=0.1 * (k + 1), step=k))
        seen = [(s.step, s.controller, round(s.rudder_command_rad, 9)) for s in states]
        assert seen == [(1, 'hold', 0.0), (2, 'pd', 0.1), (3, 'pd', 0.2), (4, 'pd', 0.3),
                        (5, 'hold', 0.3), (6, 'amidships', 0.0)]
        assert states[-1].command_timeouts == 3
        assert not _set(node, 'fault_latency_steps', 0).successful   # read-only
    finally:
        node.destroy_node()
