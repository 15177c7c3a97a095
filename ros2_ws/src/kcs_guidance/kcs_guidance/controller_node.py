"""The node loop of a controller that owns its waypoint progress (the ``Controller`` protocol).

Subscribes /kcs/path (kcs_interfaces/WaypointPath, latched) and /kcs/state
(kcs_interfaces/ShipState, NED); for each new state publishes a RudderCommand (its source
name, step k) and a GuidanceStatus on the controller's status topic (its own waypoint
progress and errors). The controller object is the one the in-process runner drives
(:func:`kcs_guidance.runner.run_closed_loop`), so that a lockstep graph run equals the
in-process run. Subclasses only build the controller and name their topics.

What the controller must offer beyond the protocol: ``switch_radius_L`` and
``final_radius_L`` (to check a path at once), ``last_errors`` (the PathErrors of the last
``act``), ``waypoints`` (its WaypointManager) and ``last_reason`` (why ``act`` gave None).
"""
from __future__ import annotations

from typing import Any, Dict, Optional

from kcs_interfaces.msg import GuidanceStatus, RudderCommand, ShipState, WaypointPath
from rclpy.node import Node

from kcs_common import messages as m
from kcs_common.node_utils import QOS_HISTORY, QOS_LATCHED, QOS_STREAM, ThrottledWarnings
from kcs_common.state import X, Y
from kcs_common.units import L_M, TIME_SCALE_S
from kcs_guidance.path_messages import receive_path
from kcs_guidance.waypoints import WaypointManager


class ControllerNode(Node):
    """State + path in, rudder command and status out, for one in-process controller.

    A subclass declares its parameters on ``self`` (``super().__init__(name)`` first), builds
    its controller from them, then calls :meth:`attach`.
    """

    def attach(self, controller: Any, source: str, status_topic: str,
               decision_period_s: float) -> None:
        """Start serving ``controller``: its commands as ``source``, status on
        ``status_topic``, each command held for ``decision_period_s`` [s]."""
        self.controller = controller
        self.source = source
        self.status_topic = status_topic
        self.decision_period_s = float(decision_period_s)
        # With history (TRANSIENT_LOCAL): a recorder whose subscription matched a moment late
        # still gets the first commands; the simulator subscribes without it (no stale ones).
        self.pub = self.create_publisher(RudderCommand, m.relative(m.TOPIC_RUDDER), QOS_HISTORY)
        self.pub_status = self.create_publisher(GuidanceStatus, m.relative(status_topic),
                                                QOS_HISTORY)
        self._path: Optional[tuple] = None
        self._needs_reset = False
        self._last_step: Optional[int] = None
        self._last_command: Optional[RudderCommand] = None
        self._finished_logged = False
        self._warn = ThrottledWarnings(self.get_logger())
        self.create_subscription(WaypointPath, m.relative(m.TOPIC_PATH), self._on_path,
                                 QOS_LATCHED)
        self.create_subscription(ShipState, m.relative(m.TOPIC_STATE), self._on_state,
                                 QOS_STREAM)

    def _on_path(self, msg: WaypointPath) -> None:
        def check(start, wp):
            # validates the path against the controller's own radii; the controller itself is
            # reset only at the next state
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
            self._warn('nopath', f'no path yet: waiting for {m.TOPIC_PATH}')
            return
        if self._last_step is not None and msg.step == self._last_step:
            # A re-offered state (the simulator had not matched the first answer): the same
            # command again; the controller does not step twice.
            if self._last_command is not None:
                self.pub.publish(self._last_command)
            return
        state = m.state_nd_from_msg(msg)
        if self._needs_reset or (self._last_step is not None and msg.step < self._last_step):
            self._reset(state, msg.step)
        delta_c = self.controller.act(state, self.decision_period_s / TIME_SCALE_S)
        self._last_step = msg.step
        if delta_c is None:
            self._last_command = None
            self._warn('nan', f'step {msg.step}: {self.controller.last_reason}')
            return
        self._last_command = RudderCommand(header=msg.header, rudder_angle_rad=float(delta_c),
                                           source=self.source, step=msg.step)
        self.pub.publish(self._last_command)
        self._publish_status(msg)

    def _reset(self, state, step: int) -> None:
        start_state = state.copy()
        start_state[X], start_state[Y] = self._path[0]
        self.controller.reset(self._path[1], start_state)
        self._needs_reset = False
        self._finished_logged = False
        self.get_logger().info(f'first command at step {step}: following the path')

    def _publish_status(self, msg: ShipState) -> None:
        status = status_message(self.controller, msg)
        self.pub_status.publish(status)
        if status.finished and not self._finished_logged:
            self._finished_logged = True
            self.get_logger().info(f'path finished at step {msg.step} '
                                   f't = {m.stamp_to_seconds(msg.header.stamp):.1f} s (status '
                                   f'on {self.status_topic})')


def status_message(controller: Any, msg: ShipState) -> GuidanceStatus:
    """GuidanceStatus (SI) of the controller's last ``act`` on state ``msg``: its errors, the
    active waypoint, finished. A controller without a desired heading reports the active
    segment's course in ``desired_heading_rad``."""
    status = GuidanceStatus(header=msg.header, step=msg.step)
    err = controller.last_errors
    if err is not None:
        status.cross_track_error_m = float(err.cross_track_error_L * L_M)
        status.along_track_m = float(err.along_track_L * L_M)
        status.course_error_rad = float(err.course_error_rad)
        status.distance_to_waypoint_m = float(err.distance_to_waypoint_L * L_M)
        status.desired_heading_rad = float(err.path_angle_rad)
    status.active_waypoint_index = int(controller.waypoints.active_index)
    status.finished = bool(controller.finished)
    return status
