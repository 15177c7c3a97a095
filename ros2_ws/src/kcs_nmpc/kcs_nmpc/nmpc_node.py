"""`ros2 run kcs_nmpc nmpc`: the NMPC path follower as a rudder controller node.

Subscribes /kcs/path (kcs_interfaces/WaypointPath, latched) and /kcs/state
(kcs_interfaces/ShipState, NED); for each new state publishes /kcs/rudder_command
(kcs_interfaces/RudderCommand, source "nmpc", step k) and /kcs/nmpc/status
(kcs_interfaces/GuidanceStatus: its waypoint progress and errors). The simulator obeys it
with `-p controller:=nmpc`, like `pd` and `ddpg`. Everything is
:class:`kcs_nmpc.nmpc.NMPCController`, the object the in-process evaluation drives, through
the node loop of :class:`kcs_guidance.controller_node.ControllerNode`. The parameters are
read-only (fixed at start): the horizon, the weights and the period the plan is shifted by.
A failed solve takes the counted fallback (shifted plan, then PD-ILOS); the node logs the
counts when the path is finished.
"""
from __future__ import annotations

from kcs_common import messages as m
from kcs_common.node_utils import ParamSpec, StartupError, declare_parameters, run_node
from kcs_common.units import TIME_SCALE_S
from kcs_guidance.controller_node import ControllerNode
from kcs_nmpc.nmpc import QP_SOLVERS, NMPCConfig, NMPCController

_D = NMPCConfig()
PARAMS = [
    ParamSpec('decision_period_s', 0.3 * TIME_SCALE_S,
              'Hold time of each command; equals the simulator step_period_s [s]',
              0.01, 600.0, read_only=True),
    ParamSpec('horizon_steps', _D.horizon_steps, 'Prediction horizon N [intervals]', 1, 400,
              read_only=True),
    ParamSpec('step_nd', _D.step_nd, 'Interval of the prediction [L/U_des]', 0.01, 5.0,
              read_only=True),
    ParamSpec('contour_weight', _D.contour_weight, 'Weight of the squared contour error',
              0.0, 1e6, read_only=True),
    ParamSpec('terminal_heading_weight', _D.terminal_heading_weight,
              'Weight of the squared heading error to the path at the horizon end', 0.0, 1e6,
              read_only=True),
    ParamSpec('rudder_weight', _D.rudder_weight, 'Weight of the squared rudder command',
              0.0, 1e6, read_only=True),
    ParamSpec('rudder_rate_weight', _D.rudder_rate_weight,
              'Weight of the squared rudder command rate', 0.0, 1e6, read_only=True),
    ParamSpec('qp_solver', _D.qp_solver, 'QP solver of each real-time iteration',
              choices=list(QP_SOLVERS), read_only=True),
    ParamSpec('source', 'nmpc', 'Source name written into each RudderCommand', read_only=True,
              check=lambda v: None if v.strip() else 'must not be empty'),
]
_CONFIG_KEYS = ('horizon_steps', 'step_nd', 'contour_weight', 'terminal_heading_weight',
                'rudder_weight', 'rudder_rate_weight', 'qp_solver')


class NMPCNode(ControllerNode):
    """State + path in, NMPC rudder command out."""

    _stats_logged = False

    def __init__(self) -> None:
        super().__init__('nmpc')
        p = declare_parameters(self, PARAMS)
        try:
            controller = NMPCController(NMPCConfig(**{k: p[k] for k in _CONFIG_KEYS}))
        except ValueError as exc:
            raise StartupError(f'invalid NMPC parameters: {exc}') from None
        self.attach(controller, p['source'], m.TOPIC_NMPC_STATUS, p['decision_period_s'])
        cfg = controller.config
        self.get_logger().info(f'NMPC: N = {cfg.horizon_steps} x {cfg.step_nd} L/U_des, '
                               f"{cfg.qp_solver}, source '{p['source']}'; waiting for "
                               f'{m.TOPIC_PATH}')

    def _publish_status(self, msg) -> None:
        super()._publish_status(msg)
        if self.controller.finished and self._finished_logged and not self._stats_logged:
            self._stats_logged = True
            st = self.controller.stats.summary()
            self.get_logger().info(
                f"NMPC decisions {st['decisions']}, solve failures {st['solve_failures']}, "
                f"fallbacks {st['fallback_sources']}, median {st['decision_ms_median']:.2f} ms")


def main(args=None) -> int:
    return run_node(NMPCNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
