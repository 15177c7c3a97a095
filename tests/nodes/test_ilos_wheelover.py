"""The ILOS node under the wheel-over rule (`-p switching_rule:=wheel_over`): in process (its
callbacks called directly, no DDS), it switches where the in-process ILOSGuidance with the same
config does, at the wheel-over distance; a bad rule is refused at start naming the parameter."""
from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.ros

CORNER_L = np.array([[10.0, 0.0], [10.0, 10.0]])     # start (0, 0): north, then 90 deg starboard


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


@pytest.mark.ros_args('-p', 'switching_rule:=wheel_over', '-p', 'wheel_over_rudder_deg:=20.0',
                      '-p', 'wheel_over_lag_L:=0.5')
def test_ilos_node_switches_at_the_wheel_over_distance_as_in_process(default_context):
    from kcs_common import messages as m
    from kcs_guidance.controllers import ILOSGuidance, PDILOSConfig
    from kcs_guidance.ilos_node import ILOSNode
    from kcs_guidance.wheelover import steady_turn_radius_L
    from kcs_sim.constants import TIME_SCALE_S
    from kcs_sim.model import initial_state

    node = ILOSNode()
    try:
        out = []
        node.pub.publish = out.append
        node._on_path(m.waypoint_path_msg('corner', (0.0, 0.0), CORNER_L))
        cfg = PDILOSConfig(switching_rule='wheel_over', wheel_over_rudder_deg=20.0,
                           wheel_over_lag_L=0.5)
        ref = ILOSGuidance(cfg)
        ref.reset(CORNER_L, (0.0, 0.0))
        dt = node._p['control_period_s'] / TIME_SCALE_S
        xs = np.arange(5.0, 10.0, 0.01)
        for k, x in enumerate(xs):
            s = initial_state(u_nd=1.0, x_L=float(x), y_L=-0.2)
            node._on_state(m.ship_state_msg(s, step=k, time_s=5.6 * k, rudder_command_rad=0.0,
                                            controller='pd'))
            want = ref.update(s, dt)
            assert out[-1].active_waypoint_index == want.errors.active_index
            assert out[-1].desired_heading_rad == pytest.approx(want.desired_heading_rad,
                                                                abs=1e-12)
        first = next(k for k, o in enumerate(out) if o.active_waypoint_index == 1)
        d_wo = steady_turn_radius_L(20.0, 'starboard') * math.tan(math.radians(45.0)) + 0.5
        assert xs[first] == pytest.approx(10.0 - d_wo, abs=0.011)
    finally:
        node.destroy_node()


@pytest.mark.ros_args('-p', 'switching_rule:=arc')
def test_ilos_node_refuses_an_unknown_switching_rule(default_context):
    from kcs_common.node_utils import StartupError
    from kcs_guidance.ilos_node import ILOSNode

    with pytest.raises(StartupError, match='switching_rule'):
        ILOSNode()
