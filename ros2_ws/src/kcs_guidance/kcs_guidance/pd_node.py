"""`ros2 run kcs_guidance pd_controller`: the PD heading controller (paper eq. 8) as a node.

Subscribes /kcs/state (kcs_interfaces/ShipState) and /kcs/guidance
(kcs_interfaces/GuidanceStatus); when both for the same step k are in, publishes
/kcs/rudder_command (kcs_interfaces/RudderCommand, source "pd", step k):
delta_c = Kp ssa(psi_d - psi) - Kd r', saturated at the rudder limit. The arithmetic is
:class:`kcs_guidance.pd.PDHeadingController`, the one the in-process PD-ILOS uses.
"""
from __future__ import annotations

import math

from kcs_interfaces.msg import GuidanceStatus, RudderCommand, ShipState
from rclpy.node import Node

from kcs_guidance.pd import KD, KP, PDHeadingController
from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_common.node_utils import (QOS_HISTORY, QOS_STREAM, ParamSpec, StartupError,
                                ThrottledWarnings, declare_parameters, run_node,
                                validate_runtime_change)

PARAMS = [
    ParamSpec('kp', KP, 'Proportional gain on the heading error [rad rudder / rad]', 0.0, 100.0),
    ParamSpec('kd', KD, "Derivative gain on r' = r L / U_des [rad rudder per unit r']",
              0.0, 100.0),
    ParamSpec('rudder_limit_deg', math.degrees(c.RUDDER_LIMIT_RAD), 'Rudder saturation [deg]',
              1.0, 90.0),
    ParamSpec('source', 'pd', 'Source name written into each RudderCommand',
              check=lambda v: None if v.strip() else 'must not be empty', read_only=True),
]


class PDNode(Node):
    """State + guidance of the same step in, rudder command out."""

    def __init__(self) -> None:
        super().__init__('pd_controller')
        self._p = declare_parameters(self, PARAMS)
        try:
            self.pd = self._make_pd()
        except ValueError as exc:
            raise StartupError(f'invalid PD parameters: {exc}') from None
        self.add_on_set_parameters_callback(lambda ps: validate_runtime_change(self, ps))
        self.add_post_set_parameters_callback(self._apply)
        # With history (TRANSIENT_LOCAL): a recorder whose subscription matched a moment late
        # still gets the first commands; the simulator subscribes without it (no stale ones).
        self.pub = self.create_publisher(RudderCommand, m.relative(m.TOPIC_RUDDER),
                                         QOS_HISTORY)
        self.create_subscription(ShipState, m.relative(m.TOPIC_STATE), self._on_state, QOS_STREAM)
        # TRANSIENT_LOCAL, as the ILOS node publishes: the guidance of state 0 may be published
        # before this subscription matched the ILOS publisher (ILOS answers each step once, the
        # simulator only re-offers the state); the history then still brings it here.
        self.create_subscription(GuidanceStatus, m.relative(m.TOPIC_GUIDANCE), self._on_guidance,
                                 QOS_HISTORY)
        self._states = {}       # step -> ShipState, waiting for its guidance
        self._guidance = {}     # step -> GuidanceStatus, waiting for its state
        self._answered = None
        self._finished_logged = False
        self._warn = ThrottledWarnings(self.get_logger())
        p = self._p
        self.get_logger().info(
            f"pd_controller up: kp {p['kp']}, kd {p['kd']}, rudder limit "
            f"{p['rudder_limit_deg']} deg, source '{p['source']}'; answering each state of "
            f'{m.TOPIC_STATE} once {m.TOPIC_GUIDANCE} has it')

    def _make_pd(self) -> PDHeadingController:
        p = self._p
        return PDHeadingController(p['kp'], p['kd'], math.radians(p['rudder_limit_deg']))

    def _apply(self, params) -> None:
        for prm in params:
            self._p[prm.name] = prm.value
            self.get_logger().info(f'parameter {prm.name} = {prm.value}')
        self.pd = self._make_pd()

    def _log_events(self, step: int, guidance: GuidanceStatus) -> None:
        """The first command of a run (after a start or a reset) and the path's end."""
        log = self.get_logger()
        if self._answered is None or step < self._answered:
            log.info(f'first command at step {step}: steering with the ILOS desired heading')
            self._finished_logged = False
        if guidance.finished and not self._finished_logged:
            self._finished_logged = True
            log.info(f'path finished at step {step} (ILOS status); still answering each state')

    def _on_state(self, msg: ShipState) -> None:
        self._states[msg.step] = msg
        self._try(msg.step)

    def _on_guidance(self, msg: GuidanceStatus) -> None:
        self._guidance[msg.step] = msg
        self._try(msg.step)

    def _try(self, step: int) -> None:
        state, guidance = self._states.get(step), self._guidance.get(step)
        if state is None or guidance is None:
            return
        # Anything older belongs to a past step (or a run before a reset): drop it.
        for table in (self._states, self._guidance):
            for k in [k for k in table if k <= step]:
                del table[k]
        if self._answered is not None and step == self._answered and step != 0:
            return
        values = (guidance.desired_heading_rad, state.heading_rad, state.yaw_rate_radps)
        if not all(math.isfinite(v) for v in values):
            self._warn('nan', f'non-finite input at step {step}: no command')
            return
        delta_c = self.pd.command(guidance.desired_heading_rad, state.heading_rad,
                                  state.yaw_rate_radps * c.TIME_SCALE_S)
        self._log_events(step, guidance)
        self._answered = step
        self.pub.publish(RudderCommand(header=state.header, rudder_angle_rad=float(delta_c),
                                       source=self._p['source'], step=step))


def main(args=None) -> int:
    return run_node(PDNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
