"""`ros2 run kcs_guidance path`: publishes a scenario's path, latched, and sets the ship's start.

/kcs/path (kcs_interfaces/WaypointPath, NED, metres; TRANSIENT_LOCAL so late joiners get it)
and /kcs/path_enu (nav_msgs/Path in ENU, frame `map`, for Foxglove and RViz). The scenario is a
name from the installed scenarios folder (`ellipse_calm`, `eight_wind`, `quadrant_1`, ...) or a
path to a YAML file; an invalid file ends the node with the loader's message (file, field,
problem) and exit code 2.

With `set_start` (default true) the node first puts the ship at the scenario's start (position
and heading, NED, and surge speed) through the simulator's reset service (`reset_service`,
kcs_interfaces/Reset), waiting for the simulator if it is not up yet, and publishes the path
once the reset is confirmed: an interactive run then reproduces the scenario's case from its
step 0. The scenario runner sets the start through the simulator's parameters and turns this
off (`set_start:=false`: the path is published at once and the simulator is not touched).
"""
from __future__ import annotations

import math
import time
from typing import Optional

from geometry_msgs.msg import PoseStamped
from kcs_interfaces.msg import WaypointPath
from kcs_interfaces.srv import Reset
from nav_msgs.msg import Path
from rclpy.node import Node

from kcs_guidance.paths import Scenario, ScenarioError, load_scenario
from kcs_sim import constants as c
from kcs_common import messages as m
from kcs_common.node_utils import QOS_LATCHED, ParamSpec, StartupError, declare_parameters, run_node


PARAMS = [
    ParamSpec('scenario', 'ellipse_calm',
              'Scenario name (kcs_guidance/scenarios/<name>.yaml) or path to a YAML file',
              read_only=True),
    ParamSpec('set_start', True, "Reset the simulator to the scenario's start (position, "
              'heading, speed) before publishing the path; false = publish at once, leave the '
              'simulator alone (the scenario runner sets the start itself)', read_only=True),
    ParamSpec('reset_service', 'simulator/reset', 'The simulator reset service '
              "(kcs_interfaces/Reset) used by set_start; relative = in this node's namespace "
              '(root: /simulator/reset; __ns:=/ship1: /ship1/simulator/reset)', read_only=True,
              check=lambda v: None if v.strip() else 'must not be empty'),
]

WAIT_LOG_PERIOD_S = 5.0   # wall seconds between "waiting for the simulator" lines
#: Wall seconds of discovery before a reset service not seen in the graph counts as absent: a
#: simulator already running is discovered within a few 100 ms on loopback (seconds when
#: the machine is loaded), and until then the node knows nothing of it.
DISCOVERY_GRACE_S = 5.0
#: Wall seconds without an answer before the reset is asked again. The simulator may have
#: served it and its response been dropped ("failed to send response (timeout)": the
#: service's writer had not matched this client's reader yet). The project's Fast DDS profile
#: makes the service wait up to 5 s for that match (docs/architecture.md, "Services under
#: load"); this covers a profile the user replaced. A reset to the same start is the same
#: reset twice.
RESET_RETRY_S = 10.0


def enu_path_msg(msg: WaypointPath) -> Path:
    """nav_msgs/Path (ENU, frame map) through the start and the waypoints of ``msg`` (NED)."""
    out = Path()
    out.header.stamp = msg.header.stamp
    out.header.frame_id = m.FRAME_MAP
    points = [(msg.start_x_north_m, msg.start_y_east_m)] + list(zip(msg.x_north_m, msg.y_east_m))
    for north, east in points:
        pose = PoseStamped()
        pose.header = out.header
        pose.pose.position.x = float(east)
        pose.pose.position.y = float(north)
        pose.pose.orientation.w = 1.0
        out.poses.append(pose)
    return out


def start_request(scenario: Scenario) -> Reset.Request:
    """The Reset request that puts the ship at ``scenario``'s start (NED, full-scale SI)."""
    return Reset.Request(x_north_m=float(scenario.start_x_L * c.L_M),
                         y_east_m=float(scenario.start_y_L * c.L_M),
                         heading_rad=float(scenario.start_psi_rad),
                         surge_mps=float(scenario.start_u_nd * c.U_DES_MPS))


def waiting_line(service: str, server_in_graph: bool, waited_s: float) -> Optional[str]:
    """What to say while ``service`` does not answer yet, None for nothing.

    A server the graph shows is up and still being matched (say so, not "start it"); one the
    graph does not show after ``DISCOVERY_GRACE_S`` of discovery is not running.
    """
    if server_in_graph:
        return f'{service} is up: waiting for its connection to complete'
    if waited_s < DISCOVERY_GRACE_S:
        return None
    return f'no {service} yet: start the simulator (or set_start:=false)'


def start_text(scenario: Scenario) -> str:
    """The start pose in words: '(14.0 L, 0.0 L) heading 90.0 deg, 12.35 m/s'."""
    return (f'({scenario.start_x_L:.1f} L, {scenario.start_y_L:.1f} L) heading '
            f'{math.degrees(scenario.start_psi_rad):.1f} deg, '
            f'{scenario.start_u_nd * c.U_DES_MPS:.2f} m/s')


class PathNode(Node):
    """Loads the scenario once, sets the ship's start (optional) and publishes the path."""

    def __init__(self) -> None:
        super().__init__('path')
        p = declare_parameters(self, PARAMS)
        try:
            scenario = load_scenario(p['scenario'])
        except (ScenarioError, FileNotFoundError, ValueError) as exc:
            # The loader's message names the known scenarios already where that helps.
            raise StartupError(f"invalid parameter 'scenario': {exc}") from None
        self.scenario = scenario
        self.msg = m.waypoint_path_msg(scenario.name, scenario.start_xy_L, scenario.waypoints_L)
        self.pub = self.create_publisher(WaypointPath, m.relative(m.TOPIC_PATH), QOS_LATCHED)
        self.pub_enu = self.create_publisher(Path, m.relative(m.TOPIC_PATH_ENU), QOS_LATCHED)
        self.published = False
        log = self.get_logger()
        log.info(f"scenario '{scenario.name}' from {scenario.source}: "
                 f'{len(self.msg.x_north_m)} waypoints, start {start_text(scenario)}')
        if not scenario.is_calm:
            log.info(f'the scenario has wind: {scenario.wind_speed_mps:g} m/s from '
                     f'{scenario.wind_from_deg:g} deg; start it with `ros2 run kcs_sim wind '
                     f'--ros-args -p speed_mps:={scenario.wind_speed_mps:g} '
                     f'-p from_direction_deg:={scenario.wind_from_deg:g}`')
        if not p['set_start']:
            self._publish_path('set_start is off: the simulator keeps its own start')
            return
        self.client = self.create_client(Reset, p['reset_service'])
        self._service = self.resolve_service_name(p['reset_service'])   # for the log
        self._future = None
        self._asked_at = -math.inf
        self._last_wait_log = -math.inf
        self._waiting_since = time.monotonic()
        self._timer = self.create_timer(0.2, self._try_reset)
        log.info(f"waiting for {self._service} to set the ship's start")

    def _publish_path(self, why: str) -> None:
        self.pub.publish(self.msg)
        self.pub_enu.publish(enu_path_msg(self.msg))
        self.published = True
        self.get_logger().info(f"path '{self.scenario.name}' published ({why})")

    def _try_reset(self) -> None:
        """Timer: call the reset once the service is there, publish when it answered."""
        service = self._service
        if self._future is None:
            if not self.client.service_is_ready():
                self._log_waiting(service)
                return
            self._future = self.client.call_async(start_request(self.scenario))
            self._asked_at = time.monotonic()
            return
        if not self._future.done():
            if time.monotonic() - self._asked_at >= RESET_RETRY_S:
                self.client.remove_pending_request(self._future)
                self._future = None
                self.get_logger().info(f'no answer from {service} in {RESET_RETRY_S:g} s: '
                                       'asking again')
            return
        self._timer.cancel()
        result = self._future.result()
        if result is not None and result.success:
            self._publish_path(f"ship set to the scenario's start {start_text(self.scenario)} "
                               f'through {service}')
        else:
            why = 'no answer' if result is None else result.message
            self.get_logger().error(f'{service} refused the start ({why}); the path is '
                                    'published, the ship starts where the simulator put it')
            self._publish_path('start not set')

    def _log_waiting(self, service: str) -> None:
        """Say, at most every WAIT_LOG_PERIOD_S, why the reset is not asked yet."""
        now = time.monotonic()
        if now - self._last_wait_log < WAIT_LOG_PERIOD_S:
            return
        in_graph = self.count_services(service) > 0    # servers only (our client is listed too)
        line = waiting_line(service, in_graph, now - self._waiting_since)
        if line is not None:
            self._last_wait_log = now
            self.get_logger().info(line)


def main(args=None) -> int:
    return run_node(PathNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
