"""Conversions between the model's prime-II state and the project's messages (no rclpy).

Messages carry full-scale SI units. The custom ShipState is in NED (x north, y east, heading
clockwise from north); the standard nav_msgs/Odometry is in ENU (REP 103/105: frame `map`,
child `base_link` with x forward, y left, z up) so that generic tools show the ship the right
way round. One place for these conversions: every node (simulator, guidance, agent) and the
comparison of recordings call them.
"""
from __future__ import annotations

import math

import numpy as np

from kcs_common import units as c
from kcs_common.angles import ssa
from kcs_common.state import DELTA, PSI, R, STATE_SIZE, U, V, X, Y

# Topic and frame names of the graph (see docs/architecture.md).
TOPIC_STATE = '/kcs/state'
TOPIC_ODOM = '/kcs/odom'
TOPIC_RUDDER = '/kcs/rudder_command'
TOPIC_WIND = '/kcs/wind'
TOPIC_CURRENT = '/kcs/current'
TOPIC_SEA_STATE = '/kcs/sea_state'
TOPIC_PATH = '/kcs/path'
TOPIC_PATH_ENU = '/kcs/path_enu'
TOPIC_GUIDANCE = '/kcs/guidance'
TOPIC_AGENT_STATUS = '/kcs/agent/status'
TOPIC_NMPC_STATUS = '/kcs/nmpc/status'
TOPIC_CLOCK = '/clock'
#: The GuidanceStatus topic on which each shipped controller (RudderCommand.source) reports its
#: waypoint progress: the ILOS node for PD-ILOS, the agent for DDPG, the NMPC node for the
#: NMPC. A user-written controller with its own source name has no entry (nothing watches its
#: progress).
STATUS_TOPIC_OF = {'pd': TOPIC_GUIDANCE, 'ddpg': TOPIC_AGENT_STATUS, 'nmpc': TOPIC_NMPC_STATUS}
#: Every status topic of the graph (the recorder keeps their history for late joiners).
STATUS_TOPICS = (TOPIC_GUIDANCE, TOPIC_AGENT_STATUS, TOPIC_NMPC_STATUS)

#: The message type of each topic the project's nodes publish (rosbag2 ``pkg/msg/Name``).
TOPIC_TYPES = {
    TOPIC_STATE: 'kcs_interfaces/msg/ShipState',
    TOPIC_ODOM: 'nav_msgs/msg/Odometry',
    TOPIC_RUDDER: 'kcs_interfaces/msg/RudderCommand',
    TOPIC_WIND: 'kcs_interfaces/msg/Wind',
    TOPIC_PATH: 'kcs_interfaces/msg/WaypointPath',
    TOPIC_PATH_ENU: 'nav_msgs/msg/Path',
    TOPIC_GUIDANCE: 'kcs_interfaces/msg/GuidanceStatus',
    TOPIC_AGENT_STATUS: 'kcs_interfaces/msg/GuidanceStatus',
    TOPIC_NMPC_STATUS: 'kcs_interfaces/msg/GuidanceStatus',
    TOPIC_CLOCK: 'rosgraph_msgs/msg/Clock',
}
FRAME_NED = 'ned'


def relative(topic: str) -> str:
    """The name a node uses for a graph topic: relative ('/kcs/state' -> 'kcs/state'), so that
    rclpy resolves it against the node's namespace (root: '/kcs/state'; `__ns:=/ship1`:
    '/ship1/kcs/state'); /clock stays global. Bags, tests and tools name the absolute form."""
    return topic if topic == TOPIC_CLOCK else topic.lstrip('/')
FRAME_MAP = 'map'
FRAME_BASE = 'base_link'


def seconds_to_stamp(t_s: float):
    """builtin_interfaces/Time for ``t_s`` seconds (>= 0), rounded to the nanosecond."""
    from builtin_interfaces.msg import Time

    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_to_seconds(stamp) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_to_ns(stamp) -> int:
    """Nanoseconds of a builtin_interfaces/Time (exact, as the recorder's stamps)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ship_state_msg(state_nd: np.ndarray, *, step: int, time_s: float,
                   rudder_command_rad: float, controller: str, rejected_commands: int = 0,
                   command_timeouts: int = 0, wind_speed_mps: float = 0.0,
                   wind_from_rad: float = 0.0, current_speed_mps: float = 0.0,
                   current_to_rad: float = 0.0):
    """kcs_interfaces/ShipState (NED, SI) for a prime-II state (7,)."""
    from kcs_interfaces.msg import ShipState

    s = state_nd
    msg = ShipState()
    msg.header.stamp = seconds_to_stamp(time_s)
    msg.header.frame_id = FRAME_NED
    msg.step = int(step)
    msg.x_north_m = float(s[X] * c.L_M)
    msg.y_east_m = float(s[Y] * c.L_M)
    msg.heading_rad = float(ssa(float(s[PSI])))
    msg.surge_mps = float(s[U] * c.U_DES_MPS)
    msg.sway_mps = float(s[V] * c.U_DES_MPS)
    msg.yaw_rate_radps = float(s[R] / c.TIME_SCALE_S)
    msg.speed_mps = float(math.hypot(s[U], s[V]) * c.U_DES_MPS)
    msg.drift_angle_rad = float(math.atan2(-s[V], s[U]))
    msg.rudder_angle_rad = float(s[DELTA])
    msg.rudder_command_rad = float(rudder_command_rad)
    msg.controller = controller
    msg.rejected_commands = int(rejected_commands)
    msg.command_timeouts = int(command_timeouts)
    msg.wind_speed_mps = float(wind_speed_mps)
    msg.wind_from_rad = float(wind_from_rad)
    msg.current_speed_mps = float(current_speed_mps)
    msg.current_to_rad = float(current_to_rad)
    return msg


def state_nd_from_msg(msg) -> np.ndarray:
    """Prime-II state (7,) ``[u, v, r, x_L, y_L, psi, delta]`` from a ShipState message.

    The heading is the message's wrapped heading. Returns non-finite values unchanged: the
    caller decides (nodes refuse to act on a non-finite state).
    """
    s = np.empty(STATE_SIZE)
    s[U] = msg.surge_mps / c.U_DES_MPS
    s[V] = msg.sway_mps / c.U_DES_MPS
    s[R] = msg.yaw_rate_radps * c.TIME_SCALE_S
    s[X] = msg.x_north_m / c.L_M
    s[Y] = msg.y_east_m / c.L_M
    s[PSI] = msg.heading_rad
    s[DELTA] = msg.rudder_angle_rad
    return s


def enu_yaw_rad(heading_rad: float) -> float:
    """ENU yaw (counter-clockwise from east) of a NED heading psi (clockwise from north) [rad]."""
    return ssa(math.pi / 2.0 - float(heading_rad))


def enu_pose(x_north_m: float, y_east_m: float, heading_rad: float) -> tuple:
    """(x_east_m, y_north_m, qz, qw): a NED position and heading as an ENU pose (REP 103).

    NED -> ENU swaps the horizontal axes; the orientation is a yaw about +z (up) of
    yaw_enu = pi/2 - psi, as the quaternion (0, 0, sin(yaw/2), cos(yaw/2)).
    """
    yaw_enu = enu_yaw_rad(heading_rad)
    return (float(y_east_m), float(x_north_m), math.sin(yaw_enu / 2.0),
            math.cos(yaw_enu / 2.0))


def odometry_msg(state_nd: np.ndarray, time_s: float):
    """nav_msgs/Odometry in ENU (map -> base_link, body FLU) for a prime-II NED state."""
    from nav_msgs.msg import Odometry

    s = state_nd
    msg = Odometry()
    msg.header.stamp = seconds_to_stamp(time_s)
    msg.header.frame_id = FRAME_MAP
    msg.child_frame_id = FRAME_BASE
    east, north, qz, qw = enu_pose(float(s[X] * c.L_M), float(s[Y] * c.L_M), float(s[PSI]))
    msg.pose.pose.position.x = east
    msg.pose.pose.position.y = north
    msg.pose.pose.orientation.z = qz
    msg.pose.pose.orientation.w = qw
    # Body FRD -> FLU: u forward, -v left, -r about up.
    msg.twist.twist.linear.x = float(s[U] * c.U_DES_MPS)
    msg.twist.twist.linear.y = float(-s[V] * c.U_DES_MPS)
    msg.twist.twist.angular.z = float(-s[R] / c.TIME_SCALE_S)
    return msg


def clock_msg(time_s: float):
    """rosgraph_msgs/Clock for ``time_s`` seconds of simulation time."""
    from rosgraph_msgs.msg import Clock

    return Clock(clock=seconds_to_stamp(time_s))


def waypoint_path_msg(name: str, start_L, waypoints_L: np.ndarray, time_s: float = 0.0):
    """kcs_interfaces/WaypointPath (NED, metres) from a start point and waypoints in L."""
    from kcs_interfaces.msg import WaypointPath

    wp = np.asarray(waypoints_L, dtype=float).reshape(-1, 2)
    msg = WaypointPath()
    msg.header.stamp = seconds_to_stamp(time_s)
    msg.header.frame_id = FRAME_NED
    msg.name = name
    msg.start_x_north_m = float(start_L[0] * c.L_M)
    msg.start_y_east_m = float(start_L[1] * c.L_M)
    msg.x_north_m = [float(v) for v in wp[:, 0] * c.L_M]
    msg.y_east_m = [float(v) for v in wp[:, 1] * c.L_M]
    return msg


def waypoints_L_from_msg(msg) -> tuple:
    """(start_L (2,), waypoints_L (M, 2)) from a WaypointPath message; shapes not validated."""
    if len(msg.x_north_m) != len(msg.y_east_m):
        raise ValueError(f'path {msg.name!r}: {len(msg.x_north_m)} north but '
                         f'{len(msg.y_east_m)} east coordinates')
    start = np.array([msg.start_x_north_m, msg.start_y_east_m]) / c.L_M
    wp = np.column_stack([np.asarray(msg.x_north_m, dtype=float),
                          np.asarray(msg.y_east_m, dtype=float)]) / c.L_M
    return start, wp.reshape(-1, 2)
