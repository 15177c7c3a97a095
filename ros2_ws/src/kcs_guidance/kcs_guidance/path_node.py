"""`ros2 run kcs_guidance path`: publishes a scenario's path, latched.

/kcs/path (kcs_interfaces/WaypointPath, NED, metres; TRANSIENT_LOCAL so late joiners get it)
and /kcs/path_enu (nav_msgs/Path in ENU, frame `map`, for Foxglove and RViz). The scenario is a
name from the installed scenarios folder (`ellipse_calm`, `eight_wind`, `quadrant_1`, ...) or a
path to a YAML file; an invalid file ends the node with the loader's message (file, field,
problem) and exit code 2.
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from kcs_interfaces.msg import WaypointPath
from nav_msgs.msg import Path
from rclpy.node import Node

from kcs_guidance.paths import ScenarioError, list_scenarios, load_scenario
from kcs_sim import messages as m
from kcs_sim.node_utils import QOS_LATCHED, ParamSpec, StartupError, declare_parameters, run_node


PARAMS = [
    ParamSpec('scenario', 'ellipse_calm',
              'Scenario name (kcs_guidance/scenarios/<name>.yaml) or path to a YAML file',
              read_only=True),
]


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


class PathNode(Node):
    """Loads the scenario once and publishes its path latched."""

    def __init__(self) -> None:
        super().__init__('path')
        p = declare_parameters(self, PARAMS)
        try:
            scenario = load_scenario(p['scenario'])
        except (ScenarioError, FileNotFoundError, ValueError) as exc:
            known = ', '.join(list_scenarios())
            raise StartupError(f"invalid parameter 'scenario': {exc} (known: {known})") from None
        self.scenario = scenario
        msg = m.waypoint_path_msg(scenario.name, scenario.start_xy_L, scenario.waypoints_L)
        self.pub = self.create_publisher(WaypointPath, m.TOPIC_PATH, QOS_LATCHED)
        self.pub_enu = self.create_publisher(Path, m.TOPIC_PATH_ENU, QOS_LATCHED)
        self.pub.publish(msg)
        self.pub_enu.publish(enu_path_msg(msg))
        self.get_logger().info(f"path '{scenario.name}': {len(msg.x_north_m)} waypoints "
                               f'from {scenario.source}')


def main(args=None) -> int:
    return run_node(PathNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
