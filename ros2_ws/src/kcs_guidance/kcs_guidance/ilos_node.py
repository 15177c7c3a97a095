"""`ros2 run kcs_guidance ilos`: ILOS guidance (Fossen 2021) as a node.

Subscribes /kcs/path (kcs_interfaces/WaypointPath, latched) and /kcs/state
(kcs_interfaces/ShipState); publishes /kcs/guidance (kcs_interfaces/GuidanceStatus) for each
new state: desired heading, cross-track error to the active segment, course error, distance to
the active waypoint, waypoint index, integral state, finished. The arithmetic is
:class:`kcs_guidance.controllers.ILOSGuidance`, the same object the in-process PD-ILOS uses,
so a lockstep ROS run equals the in-process run. An invalid path message is refused with a
warning and the previous path is kept; a non-finite state produces no output.
`ros2 param set` on lookahead_L, integral_gain, control_period_s, rudder_limit_deg applies at
the next state (path, waypoint and integral kept); the radii and the switching rule with its
wheel-over settings are read-only (``switching_rule:=wheel_over`` passes each waypoint at its
wheel-over distance R tan(theta/2) + lag, ``kcs_guidance.wheelover``).
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
from kcs_interfaces.msg import GuidanceStatus, ShipState, WaypointPath
from rclpy.node import Node

from kcs_guidance.controllers import CONTROL_PERIOD_ND, ILOSGuidance, PDILOSConfig
from kcs_guidance.path_messages import receive_path
from kcs_guidance.pd import command_at_limit
from kcs_guidance.waypoints import SWITCHING_RULES
from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_common.node_utils import (QOS_LATCHED, QOS_HISTORY, QOS_STREAM, ParamSpec,
                                StartupError, ThrottledWarnings, declare_parameters,
                                enable_runtime_changes, run_node)

_DEFAULTS = PDILOSConfig()

PARAMS = [
    ParamSpec('lookahead_L', _DEFAULTS.lookahead_L, 'ILOS lookahead distance Delta [L]',
              0.1, 100.0),
    ParamSpec('integral_gain', _DEFAULTS.kappa, 'ILOS integral gain kappa [-]', 0.0, 10.0),
    ParamSpec('switch_radius_L', _DEFAULTS.switch_radius_L,
              'Circle of acceptance of intermediate waypoints [L] (a path is checked against '
              'it when it arrives: read-only)', 0.01, 100.0, read_only=True),
    ParamSpec('final_radius_L', _DEFAULTS.final_radius_L,
              'Circle of acceptance of the last waypoint [L] (read-only)', 0.01, 100.0,
              read_only=True),
    ParamSpec('switching_rule', _DEFAULTS.switching_rule,
              'Waypoint switching: "acceptance" (circle of acceptance or passing the normal) or '
              '"wheel_over" (at the wheel-over distance R tan(theta/2) + lag before each '
              'waypoint; switch_radius_L unused) (read-only)', choices=SWITCHING_RULES,
              read_only=True),
    ParamSpec('wheel_over_rudder_deg', _DEFAULTS.wheel_over_rudder_deg,
              'Rudder angle whose steady turning radius R (the MMG model) sets the wheel-over '
              'distance; smaller = wider turn, earlier switch [deg] (read-only)', 0.1, 35.0,
              read_only=True),
    ParamSpec('wheel_over_lag_L', _DEFAULTS.wheel_over_lag_L,
              'Lag allowance U t_lag added to the wheel-over distance [L] (read-only)', 0.0,
              100.0, read_only=True),
    ParamSpec('control_period_s', CONTROL_PERIOD_ND * c.TIME_SCALE_S,
              'Integration step of the ILOS integral; equals the simulator step_period_s [s]',
              0.01, 600.0),
    ParamSpec('rudder_limit_deg', math.degrees(_DEFAULTS.rudder_limit_rad),
              'Rudder limit; a command at the limit is saturated (anti-windup) [deg]', 1.0, 90.0),
]


class ILOSNode(Node):
    """State + path in, guidance status out."""

    def __init__(self) -> None:
        super().__init__('ilos')
        p = declare_parameters(self, PARAMS)
        self._p = p
        try:
            self.guidance = self._make_guidance()
        except ValueError as exc:
            raise StartupError(f'invalid ILOS parameters: {exc}') from None
        enable_runtime_changes(self, self._p, apply=self._retune, check=self._config_problem)
        self.pub = self.create_publisher(GuidanceStatus, m.relative(m.TOPIC_GUIDANCE), QOS_HISTORY)
        self.create_subscription(WaypointPath, m.relative(m.TOPIC_PATH), self._on_path, QOS_LATCHED)
        self.create_subscription(ShipState, m.relative(m.TOPIC_STATE), self._on_state, QOS_STREAM)
        self._path = None          # (start_L, waypoints_L)
        self._last_step = None
        self._last_status = None
        self._finished_logged = False
        self._warn = ThrottledWarnings(self.get_logger())
        self.get_logger().info(
            f"ilos up: lookahead {p['lookahead_L']} L, integral gain {p['integral_gain']}, "
            f"switching {p['switching_rule']}, switch radius {p['switch_radius_L']} L; "
            f"waiting for {m.TOPIC_PATH}")

    def _config_problem(self, values: dict) -> Optional[str]:
        try:
            self._config(values)
        except ValueError as exc:
            return f'invalid ILOS parameters: {exc}'
        return None

    def _retune(self, values: dict) -> None:
        """`ros2 param set`: the running guidance takes the new gains at the next state (its
        path, active waypoint and integral kept)."""
        self.guidance.retune(self._config(values))
        self.get_logger().info(f'ILOS retuned: {self.guidance.config.to_dict()}')

    def _make_guidance(self) -> ILOSGuidance:
        return ILOSGuidance(self._config(self._p))

    @staticmethod
    def _config(p: dict) -> PDILOSConfig:
        return PDILOSConfig(lookahead_L=p['lookahead_L'], kappa=p['integral_gain'],
                           switch_radius_L=p['switch_radius_L'],
                           final_radius_L=p['final_radius_L'],
                           rudder_limit_rad=math.radians(p['rudder_limit_deg']),
                           switching_rule=p['switching_rule'],
                           wheel_over_rudder_deg=p['wheel_over_rudder_deg'],
                           wheel_over_lag_L=p['wheel_over_lag_L'])

    def _on_path(self, msg: WaypointPath) -> None:
        def make(start, wp) -> ILOSGuidance:
            candidate = self._make_guidance()
            candidate.reset(wp, start)   # validates the path and the switching radii
            return candidate
        got = receive_path(msg, make, self._warn, self.get_logger(),
                           note=': guiding from the next state')
        if got is not None:
            self._path = got[:2]
            self.guidance = got[2]
            self._last_step = None
            self._last_status = None
            self._finished_logged = False

    def _on_state(self, msg: ShipState) -> None:
        if self._path is None:
            self._warn('nopath', 'no path yet: waiting for /kcs/path')
            return
        if self._last_step is not None and msg.step == self._last_step:
            # The simulator re-offers state 0 until it is answered: the answer may have been
            # published before the simulator (or the PD node) matched, and lost. Publish the
            # same status again; the guidance does not integrate twice.
            if self._last_status is not None:
                self.pub.publish(self._last_status)
            return
        state = m.state_nd_from_msg(msg)
        if not np.all(np.isfinite(state)):
            self._warn('nan', f'non-finite ship state at step {msg.step}: no guidance output')
            return
        if self._last_step is not None and msg.step < self._last_step:
            self.guidance.reset(self._path[1], self._path[0])   # the simulator was reset
            self._finished_logged = False
            self.get_logger().info(f'the simulator restarted (step {self._last_step} -> '
                                   f'{msg.step}): guidance starts the path over')
        first = self._last_step is None or msg.step < self._last_step
        saturated = (not first) and command_at_limit(
            msg.rudder_command_rad, math.radians(self._p['rudder_limit_deg']))
        dt_nd = self._p['control_period_s'] / c.TIME_SCALE_S
        out = self.guidance.update(state, dt_nd, previous_command_saturated=saturated)
        self._last_step = msg.step
        err = out.errors
        status = GuidanceStatus()
        status.header = msg.header
        status.step = msg.step
        status.desired_heading_rad = float(out.desired_heading_rad)
        status.cross_track_error_m = float(err.cross_track_error_L * c.L_M)
        status.along_track_m = float(err.along_track_L * c.L_M)
        status.course_error_rad = float(err.course_error_rad)
        status.distance_to_waypoint_m = float(err.distance_to_waypoint_L * c.L_M)
        status.active_waypoint_index = int(err.active_index)
        status.ilos_integral_m = float(out.y_int_L * c.L_M)
        status.finished = bool(self.guidance.finished)
        self.pub.publish(status)
        self._last_status = status
        if status.finished and not self._finished_logged:
            self._finished_logged = True
            self.get_logger().info(f'path finished at step {msg.step} '
                                   f't = {m.stamp_to_seconds(msg.header.stamp):.1f} s: last '
                                   f'waypoint reached (status on {m.TOPIC_GUIDANCE})')


def main(args=None) -> int:
    return run_node(ILOSNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
