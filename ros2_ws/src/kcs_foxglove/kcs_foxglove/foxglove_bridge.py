"""`ros2 run kcs_foxglove foxglove_bridge`: the live view, a Foxglove WebSocket server.

    ros2 run kcs_foxglove foxglove_bridge [--ros-args -p port:=8765 -p host:=127.0.0.1]

Subscribes to every ship of the graph (each namespace that has a `<ns>/kcs/state`, found
again every second) and serves, through the `foxglove` SDK's WebSocket server, the topics of
`kcs_foxglove.foxglove_core` (scene, pose, tf, series under `<ns>/kcs/viz/`). Time is the
simulation's: the server has the `time` capability and broadcasts /clock, and each message is
logged at the simulation time of the state it shows. The server binds to 127.0.0.1 unless
`host` says otherwise, and says so at start; a port in use stops the node at start with the
port named (exit 2). Open it in Foxglove with "Open connection" -> ws://127.0.0.1:8765 and the
layout `ros2_ws/src/kcs_foxglove/layouts/kcs_live.json` (docs/foxglove.md).
"""
from __future__ import annotations

import json
from typing import Dict

import foxglove
from foxglove.channels import FrameTransformsChannel, PoseInFrameChannel, SceneUpdateChannel
from kcs_interfaces.msg import GuidanceStatus, ShipState, WaypointPath
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from kcs_foxglove import foxglove_core as fc
from kcs_common import messages as m
from kcs_common.node_utils import (QOS_HISTORY, QOS_LATCHED, ParamSpec, StartupError,
                                ThrottledWarnings, declare_parameters,
                                enable_runtime_changes, run_node)

PARAMS = [
    ParamSpec('host', '127.0.0.1', 'Address the WebSocket server binds to (127.0.0.1: this '
              'machine only; 0.0.0.0 serves every interface; read-only: the server is bound at '
              'start)', read_only=True,
              check=lambda v: None if v.strip() else 'must not be empty'),
    ParamSpec('port', 8765, 'TCP port of the WebSocket server (0: any free port; read-only: '
              'the server is bound at start)', 0, 65535, read_only=True),
    ParamSpec('lookahead_L', fc.LOOKAHEAD_L, 'ILOS lookahead distance drawn [L] (the ilos '
              "node's lookahead_L; `param set`: drawn from the next state)", 0.01, 100.0),
    ParamSpec('discovery_period_s', 1.0, 'Wall seconds between searches for new ship '
              'namespaces (read-only: the timer is fixed at start)', 0.1, 60.0, read_only=True),
]


class _ShipChannels:
    """The Foxglove channels of one ship."""

    def __init__(self, view: fc.ShipView) -> None:
        self.scene = SceneUpdateChannel(view.topic('scene'))
        self.pose = PoseInFrameChannel(view.topic('pose'))
        self.tf = FrameTransformsChannel(view.topic('tf'))
        self.series = foxglove.Channel(view.topic('series'), schema=fc.SERIES_SCHEMA,
                                       message_encoding='json')


class FoxgloveBridge(Node):
    """Thin ROS shell: subscriptions in, `foxglove_core` conversions, channels out."""

    def __init__(self) -> None:
        super().__init__('foxglove_bridge')
        self._p = declare_parameters(self, PARAMS)
        enable_runtime_changes(self, self._p)   # lookahead_L is read at each state
        self._warn = ThrottledWarnings(self.get_logger())
        host, port = self._p['host'], self._p['port']
        try:
            self.server = foxglove.start_server(
                name='kcs_autopilot', host=host, port=port,
                capabilities=[foxglove.Capability.Time])
        except Exception as exc:  # the SDK raises a RuntimeError naming the OS error
            raise StartupError(f"cannot serve on {host}:{port} (parameter 'port'): {exc}; "
                               'is another bridge running? choose another port') from None
        where = 'loopback only' if host in ('127.0.0.1', 'localhost', '::1') \
            else 'REACHABLE FROM OTHER MACHINES'
        self.get_logger().info(f'Foxglove WebSocket server on ws://{host}:{self.server.port} '
                               f'({where}); open it in Foxglove: Open connection -> '
                               f'Foxglove WebSocket -> ws://{host}:{self.server.port}')
        self.views: Dict[str, fc.ShipView] = {}
        self.channels: Dict[str, _ShipChannels] = {}
        self.create_subscription(Clock, m.TOPIC_CLOCK, self._on_clock, 10)
        self._discover()
        self.create_timer(self._p['discovery_period_s'], self._discover)

    # --- ships ----------------------------------------------------------------------------
    def _discover(self) -> None:
        """Add a ShipView for every `<ns>/kcs/state` in the graph (and the root one)."""
        namespaces = {''}
        for name, _ in self.get_topic_names_and_types():
            if name.endswith(m.TOPIC_STATE):
                namespaces.add(name[: -len(m.TOPIC_STATE)])
        for ns in sorted(namespaces - set(self.views)):
            self._add_ship(ns)

    def _add_ship(self, ns: str) -> None:
        view = fc.ShipView(namespace=ns)
        self.views[ns] = view
        self.channels[ns] = _ShipChannels(view)
        self.create_subscription(ShipState, ns + m.TOPIC_STATE,
                                 lambda msg: self._safely(self._on_state, ns, msg), QOS_HISTORY)
        self.create_subscription(WaypointPath, ns + m.TOPIC_PATH,
                                 lambda msg: self._safely(self._on_path, ns, msg), QOS_LATCHED)
        for topic in m.STATUS_TOPICS:
            self.create_subscription(
                GuidanceStatus, ns + topic,
                lambda msg, t=topic: self._safely(self._on_status, ns, msg, t), QOS_HISTORY)
        if ns:
            self.get_logger().info(f"ship '{ns}': serving {view.topic('*')}")
        else:
            self.get_logger().info(f"serving {view.topic('*')} (scene, pose, tf, series)")

    def _safely(self, handler, *args) -> None:
        """A bad message is logged (throttled), never the end of the bridge."""
        try:
            handler(*args)
        except (ValueError, TypeError, AttributeError, IndexError) as exc:
            self._warn(f'bad-{handler.__name__}', f'ignored a message: {exc}')

    # --- callbacks ------------------------------------------------------------------------
    def _on_clock(self, msg: Clock) -> None:
        self.server.broadcast_time(fc.time_ns(m.stamp_to_seconds(msg.clock)))

    def _on_state(self, ns: str, msg: ShipState) -> None:
        view, ch = self.views[ns], self.channels[ns]
        if not view.on_state(msg):
            return
        log_time = fc.time_ns(m.stamp_to_seconds(msg.header.stamp))
        ch.pose.log(fc.ship_pose(msg), log_time=log_time)
        ch.tf.log(fc.ship_transform(view), log_time=log_time)
        ch.scene.log(fc.scene_update(view, self._p['lookahead_L']), log_time=log_time)
        if view.series_due():                  # its status came first
            self._log_series(ns)

    def _on_path(self, ns: str, msg: WaypointPath) -> None:
        if len(msg.x_north_m) != len(msg.y_east_m):
            raise ValueError(f'path {msg.name!r}: {len(msg.x_north_m)} north but '
                             f'{len(msg.y_east_m)} east coordinates')
        self.views[ns].path = msg
        self.get_logger().info(f"{ns or '/'}: path '{msg.name}' ({len(msg.x_north_m)} "
                               'waypoints) received')

    def _on_status(self, ns: str, msg: GuidanceStatus, topic: str) -> None:
        view = self.views[ns]
        view.status[topic] = msg
        if view.series_due():                  # its state came first
            self._log_series(ns)

    def _log_series(self, ns: str) -> None:
        row = fc.series_row(self.views[ns])
        self.channels[ns].series.log(json.dumps(row), log_time=fc.time_ns(row['time_s']))

    def close(self) -> None:
        """Stop the server (run_node calls this before the node is destroyed)."""
        self.server.stop()


def main(args=None) -> int:
    return run_node(FoxgloveBridge, args)


if __name__ == '__main__':
    raise SystemExit(main())
