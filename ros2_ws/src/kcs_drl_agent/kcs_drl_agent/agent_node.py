"""`ros2 run kcs_drl_agent agent`: the trained DDPG policy as a rudder controller node.

Subscribes /kcs/path (kcs_interfaces/WaypointPath, latched) and /kcs/state
(kcs_interfaces/ShipState); for each new state publishes /kcs/rudder_command
(kcs_interfaces/RudderCommand, source "ddpg", step k) and /kcs/agent/status
(kcs_interfaces/GuidanceStatus: its own waypoint progress and errors, the controller's
``last_errors``; desired_heading_rad carries the active segment's course).
Every parameter is read-only (`param set` says so): the policy, its configuration and the
hold time (which an absolute policy does not use) are fixed at start.
Everything is :class:`kcs_drl_agent.controller.DDPGController`, the object the in-process
evaluation drives. Weights load safely (safetensors); a missing, truncated or mismatched file
ends the node at start with a message naming the file (exit 2), never a random policy. A
non-finite state gives no command and a warning.
"""
from __future__ import annotations

from kcs_interfaces.msg import GuidanceStatus, RudderCommand, ShipState, WaypointPath
from rclpy.node import Node

from kcs_drl_agent.controller import DDPGController, resolve_policy
from kcs_drl_agent.policy import PolicyLoadError
from kcs_guidance.path_messages import receive_path
from kcs_guidance.waypoints import WaypointManager
from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_sim.model import X, Y
from kcs_common.node_utils import (QOS_LATCHED, QOS_HISTORY, QOS_STREAM, ParamSpec,
                                StartupError, ThrottledWarnings, declare_parameters,
                                run_node)


PARAMS = [
    ParamSpec('model', '', 'A shipped policy by name (ddpg_paper, sac_paper, '
              'groups/<name>) or a policy metadata file (<name>.json beside '
              '<name>.safetensors); empty = the shipped default', read_only=True),
    ParamSpec('decision_period_s', 0.3 * c.TIME_SCALE_S,
              'Hold time of each command; equals the simulator step_period_s [s] (read-only: '
              'fixed at start, as the simulator step; an absolute policy does not use it, a '
              "residual one's PD-ILOS base integrates with it)", 0.01, 600.0, read_only=True),
    ParamSpec('switch_radius_L', 0.0, 'Circle of acceptance of intermediate waypoints [L]; '
              '0 = the value in the policy metadata', 0.0, 100.0, read_only=True),
    ParamSpec('observation', '', 'Observation components the agent is configured for, comma '
              'separated (kcs_drl_agent.observation names); a policy with others is refused; '
              'empty = the policy\'s', read_only=True),
    ParamSpec('action_mode', '', 'Action option the agent is configured for (absolute, '
              'residual); a policy with another is refused; empty = the policy\'s',
              choices=['', 'absolute', 'residual'], read_only=True),
    ParamSpec('source', 'ddpg', 'Source name written into each RudderCommand', read_only=True,
              check=lambda v: None if v.strip() else 'must not be empty'),
]


class AgentNode(Node):
    """State + path in, rudder command out."""

    def __init__(self) -> None:
        super().__init__('agent')
        p = declare_parameters(self, PARAMS)
        self._p = p
        kwargs = {'switch_radius_L': p['switch_radius_L']} if p['switch_radius_L'] > 0 else {}
        if p['observation'].strip():
            kwargs['observation_names'] = tuple(n.strip() for n in p['observation'].split(','))
        if p['action_mode']:
            kwargs['action_mode'] = p['action_mode']
        try:
            self.controller = DDPGController.from_file(resolve_policy(p['model']), **kwargs)
        except (PolicyLoadError, OSError, ValueError) as exc:
            raise StartupError(f"invalid parameter 'model': cannot load policy: {exc}") from None
        # With history (TRANSIENT_LOCAL): a recorder whose subscription matched a moment late
        # still gets the first commands; the simulator subscribes without it (no stale ones).
        self.pub = self.create_publisher(RudderCommand, m.relative(m.TOPIC_RUDDER),
                                         QOS_HISTORY)
        self.pub_status = self.create_publisher(GuidanceStatus, m.relative(m.TOPIC_AGENT_STATUS),
                                                QOS_HISTORY)
        self.create_subscription(WaypointPath, m.relative(m.TOPIC_PATH), self._on_path, QOS_LATCHED)
        self.create_subscription(ShipState, m.relative(m.TOPIC_STATE), self._on_state, QOS_STREAM)
        self._path = None
        self._needs_reset = False
        self._last_step = None
        self._last_command = None
        self._finished_logged = False
        self._warn = ThrottledWarnings(self.get_logger())
        self.get_logger().info(f'DDPG policy from {self.controller.source} (switch radius '
                               f"{self.controller.switch_radius_L} L), source '{p['source']}'; "
                               f'waiting for {m.TOPIC_PATH}')

    def _on_path(self, msg: WaypointPath) -> None:
        def check(start, wp):
            # validates the path and checks it against the agent's own switching radii; the
            # controller itself is only reset at the next state
            WaypointManager(self.controller.switch_radius_L,
                            self.controller.final_radius_L).reset(wp, start)
        got = receive_path(msg, check, self._warn, self.get_logger())
        if got is not None:
            self._path = got[:2]
            self._needs_reset = True
            self._last_step = None
            self._last_command = None

    def _on_state(self, msg: ShipState) -> None:
        if self._path is None:
            self._warn('nopath', 'no path yet: waiting for /kcs/path')
            return
        if self._last_step is not None and msg.step == self._last_step:
            # A re-offered state 0 (the simulator had not matched the first answer): the same
            # command again; the controller does not step twice.
            if self._last_command is not None:
                self.pub.publish(self._last_command)
            return
        state = m.state_nd_from_msg(msg)
        if self._needs_reset or (self._last_step is not None and msg.step < self._last_step):
            start_state = state.copy()
            start_state[X], start_state[Y] = self._path[0]
            self.controller.reset(self._path[1], start_state)
            self._needs_reset = False
            self._finished_logged = False
            self.get_logger().info(f'first command at step {msg.step}: following the path')
        delta_c = self.controller.act(state, self._p['decision_period_s'] / c.TIME_SCALE_S)
        self._last_step = msg.step
        if delta_c is None:
            self._last_command = None
            self._warn('nan', f'step {msg.step}: {self.controller.last_reason}')
            return
        self._last_command = RudderCommand(header=msg.header, rudder_angle_rad=float(delta_c),
                                           source=self._p['source'], step=msg.step)
        self.pub.publish(self._last_command)
        status = self._status(msg)
        self.pub_status.publish(status)
        if status.finished and not self._finished_logged:
            self._finished_logged = True
            self.get_logger().info(f'path finished at step {msg.step} '
                                   f't = {m.stamp_to_seconds(msg.header.stamp):.1f} s (status '
                                   f'on {m.TOPIC_AGENT_STATUS})')

    def _status(self, msg: ShipState) -> GuidanceStatus:
        status = GuidanceStatus(header=msg.header, step=msg.step)
        err = self.controller.last_errors   # the PathErrors of this act (chi_e included)
        if err is not None:
            status.cross_track_error_m = float(err.cross_track_error_L * c.L_M)
            status.along_track_m = float(err.along_track_L * c.L_M)
            status.course_error_rad = float(err.course_error_rad)
            status.distance_to_waypoint_m = float(err.distance_to_waypoint_L * c.L_M)
            # The agent has no desired heading; report the active segment's course instead.
            status.desired_heading_rad = float(err.path_angle_rad)
        status.active_waypoint_index = int(self.controller.waypoints.active_index)
        status.finished = bool(self.controller.finished)
        return status


def main(args=None) -> int:
    return run_node(AgentNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
