"""`ros2 run kcs_drl_agent agent`: the trained DDPG policy as a rudder controller node.

Subscribes /kcs/path (kcs_interfaces/WaypointPath, latched) and /kcs/state
(kcs_interfaces/ShipState); for each new state publishes /kcs/rudder_command
(kcs_interfaces/RudderCommand, source "ddpg", step k) and /kcs/agent/status
(kcs_interfaces/GuidanceStatus: its own waypoint progress and errors, the controller's
``last_errors``; desired_heading_rad carries the active segment's course).
Every parameter is read-only (`param set` says so): the policy, its configuration and the
hold time (which an absolute policy does not use) are fixed at start.
Everything is :class:`kcs_drl_agent.controller.DDPGController`, the object the in-process
evaluation drives, through the node loop of :class:`kcs_guidance.controller_node.ControllerNode`
(the NMPC node's too). Weights load safely (safetensors); a missing, truncated or mismatched file
ends the node at start with a message naming the file (exit 2), never a random policy. A
non-finite state gives no command and a warning.
"""
from __future__ import annotations

from kcs_common import messages as m
from kcs_common.node_utils import ParamSpec, StartupError, declare_parameters, run_node
from kcs_drl_agent.controller import DDPGController, resolve_policy
from kcs_drl_agent.policy import PolicyLoadError
from kcs_guidance.controller_node import ControllerNode
from kcs_sim import constants as c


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


class AgentNode(ControllerNode):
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
            controller = DDPGController.from_file(resolve_policy(p['model']), **kwargs)
        except (PolicyLoadError, OSError, ValueError) as exc:
            raise StartupError(f"invalid parameter 'model': cannot load policy: {exc}") from None
        self.attach(controller, p['source'], m.TOPIC_AGENT_STATUS, p['decision_period_s'])
        self.get_logger().info(f'DDPG policy from {controller.source} (switch radius '
                               f"{controller.switch_radius_L} L), source '{p['source']}'; "
                               f'waiting for {m.TOPIC_PATH}')


def main(args=None) -> int:
    return run_node(AgentNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
