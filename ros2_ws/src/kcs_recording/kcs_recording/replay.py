"""`ros2 run kcs_recording replay`: publish a recorded run again, with its original timing.

    ros2 run kcs_recording replay --ros-args -p bag:=runs/NAME [-p rate:=1.0] [-p loop:=false]
        [-p publish_clock:=true] [-p start_delay_s:=1.0] [-p wait_for_subscribers:=0]

Publishes every topic of a rosbag2 MCAP recording (made by `kcs_recording recorder`) in bag-time
order, message k at ``t_wall0 + (stamp_k - stamp_0) / rate`` (bag timestamps, see
docs/recording.md), the CDR bytes as they were recorded (no deserialisation). /clock comes from
the bag (`publish_clock:=false` leaves it out; a bag without /clock gets one Clock per new
bag timestamp). /kcs/path (and any topic recorded with TRANSIENT_LOCAL publishers) is
published latched; the other topics RELIABLE with a deep history. `start_delay_s` gives the
subscribers time to match before the first message (`wait_for_subscribers:=N` starts as soon
as every publisher has N matched subscribers, start_delay_s being then the longest wait).
With `loop:=true` the bag starts over after its last message, otherwise the node exits 0 once
everything was published and acknowledged. `ros2 param set /replay rate 4.0` changes the
speed from that moment on (kcs_recording.playback), `loop` is read at the end of each pass;
the other parameters are read-only. A missing, unfinished, truncated or foreign
recording is refused at start with a message naming the file (exit 2).
"""
from __future__ import annotations

import sys
import time
from typing import Dict, Optional

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile

from kcs_recording import bag_io
from kcs_common import messages as m
from kcs_recording.playback import PlaybackClock
from kcs_common.node_utils import (QOS_HISTORY, QOS_LATCHED, QOS_STREAM, ParamSpec, StartupError,
                                declare_parameters, enable_runtime_changes, node_running, qos_like,
                                run_node)
from kcs_recording.recorder import HISTORY_TOPICS, LATCHED_DEPTH, LATCHED_TOPICS, msg_class

PARAMS = [
    ParamSpec('bag', '', 'rosbag2 folder to replay, e.g. runs/ellipse_calm_pd', read_only=True,
              check=lambda v: None if v.strip() else 'is required (-p bag:=runs/NAME)'),
    ParamSpec('rate', 1.0, 'Replay speed: bag seconds per wall second (`param set`: from that '
              'moment on)', 1e-3, 1e6),
    ParamSpec('loop', False, 'Start over after the last message (`param set`: decides at the '
              'end of the current pass)'),
    ParamSpec('publish_clock', True, 'Publish /clock (from the bag) (read-only: the '
              'publishers are made at start)', read_only=True),
    ParamSpec('start_delay_s', 1.0, 'Wall seconds between start-up and the first message, for '
              'subscribers to match (with wait_for_subscribers: the longest wait)', 0.0, 3600.0,
              read_only=True),
    ParamSpec('wait_for_subscribers', 0, 'Start as soon as every publisher has this many '
              'matched subscribers (0: just wait start_delay_s)', 0, 1000, read_only=True),
]
_SETTLE_S = 0.25    # after the publishers matched: time for the subscribers' side to match too
_MAX_WAIT_S = 0.1   # longest single wait, so that parameters and signals are served


class ReplayNode(Node):
    """Publishes the bag's CDR bytes on publishers of the recorded types."""

    def __init__(self) -> None:
        super().__init__('replay')
        p = declare_parameters(self, PARAMS)
        self._p = p
        self.clock = PlaybackClock(p['rate'])
        # rate re-anchors the schedule now; loop is read at the end of each pass
        enable_runtime_changes(self, self._p, apply=self._retime)
        try:
            self.info = bag_io.open_bag(p['bag'])
        except bag_io.BagError as exc:
            raise StartupError(str(exc)) from None
        wrong = bag_io.type_mismatches(self.info)
        if wrong:
            raise StartupError(f"{self.info.path}: not replayed, topics with another type than "
                               f"the project's: {'; '.join(wrong)}")
        self._pubs: Dict[str, object] = {}
        self.counts: Dict[str, int] = {}
        has_clock = self.info.topic_types.get(m.TOPIC_CLOCK) == bag_io.CLOCK_TYPE
        for topic, msgtype in sorted(self.info.topic_types.items()):
            if topic == m.TOPIC_CLOCK and not p['publish_clock']:
                continue
            try:
                cls = msg_class(msgtype)
            except (ImportError, AttributeError, ValueError) as exc:
                self.get_logger().warning(f'not replaying {topic}: type {msgtype} unknown here '
                                          f'({exc})')
                continue
            # Relative (/clock global): the bag's names in the root namespace, a ship's own
            # under `__ns:=/ship1` (docs/architecture.md, several ships).
            self._pubs[topic] = self.create_publisher(cls, m.relative(topic), self._qos(topic))
        self._synth_clock = None
        if p['publish_clock'] and not has_clock:
            self._synth_clock = self.create_publisher(msg_class(bag_io.CLOCK_TYPE),
                                                      m.TOPIC_CLOCK, QOS_HISTORY)
        if not self._pubs:
            raise StartupError(f'{self.info.path}: none of the recorded types can be published '
                               f'here ({sorted(set(self.info.topic_types.values()))})')
        self.get_logger().info(
            f"replaying '{self.info.path}' ({sum(self.info.topic_counts.values())} messages, "
            f'{self.info.duration_ns * 1e-9:.1f} s of bag time) at rate {p["rate"]:g}'
            f'{", looping" if p["loop"] else ""}')

    def _qos(self, topic: str) -> QoSProfile:
        """As the live graph publishes the topic (kcs_common.node_utils), or as recorded."""
        if topic in HISTORY_TOPICS:
            return QOS_HISTORY
        offered = self._offered_durabilities(topic)
        latched = topic in LATCHED_TOPICS or (offered and all(d == 'transient_local'
                                                             for d in offered))
        return qos_like(QOS_LATCHED, depth=LATCHED_DEPTH) if latched else QOS_STREAM

    def _offered_durabilities(self, topic: str) -> list:
        from rosbags.rosbag2 import Reader

        try:
            with Reader(self.info.path) as reader:
                return [q.durability.name.lower() for c in reader.connections if c.topic == topic
                        for q in c.ext.offered_qos_profiles]
        except Exception:
            return []

    def _retime(self, values: dict) -> None:
        if values['rate'] != self.clock.rate:
            self.clock.set_rate(values['rate'], time.monotonic())
            self.get_logger().info(f"rate {values['rate']:g} from now on")

    # --- playback ------------------------------------------------------------------------
    def _wait_until(self, executor, due) -> bool:
        """Serve callbacks until the monotonic time ``due`` (a number, or a callable read
        again after each callback: a rate change moves it); False once the node is to stop
        (a SIGINT or SIGTERM) or its context is down."""
        while node_running(self.context):
            left = (due() if callable(due) else due) - time.monotonic()
            if left <= 0.0:
                return True
            executor.spin_once(timeout_sec=min(left, _MAX_WAIT_S))
        return False

    def _wait_for_start(self, executor) -> bool:
        deadline = time.monotonic() + self._p['start_delay_s']
        need = self._p['wait_for_subscribers']
        if need > 0:
            pubs = list(self._pubs.values())
            while time.monotonic() < deadline and node_running(self.context):
                if all(p.get_subscription_count() >= need for p in pubs):
                    deadline = min(deadline, time.monotonic() + _SETTLE_S)
                    break
                executor.spin_once(timeout_sec=0.02)
            else:
                self.get_logger().warning(f'starting without {need} subscriber(s) on every '
                                          'topic')
        return self._wait_until(executor, deadline)

    def play(self, executor) -> None:
        """Publish the bag (over and over with loop); returns when done or shut down."""
        if not self._wait_for_start(executor):
            return
        passes = 0
        while True:
            t0_bag: Optional[int] = None
            last_clock: Optional[int] = None
            try:
                for topic, _, stamp_ns, data in bag_io.iter_raw(self.info.path):
                    if t0_bag is None:
                        t0_bag = stamp_ns
                        self.clock.start(time.monotonic(), stamp_ns)
                    if not self._wait_until(executor,
                                            lambda: self.clock.due_wall_s(stamp_ns)):
                        return
                    if self._synth_clock is not None and stamp_ns != last_clock:
                        self._synth_clock.publish(m.clock_msg(stamp_ns * 1e-9))
                        last_clock = stamp_ns
                    pub = self._pubs.get(topic)
                    if pub is not None:
                        try:
                            pub.publish(data)
                        except Exception:
                            if self.context.ok():
                                raise
                            return   # shut down (SIGTERM) between the check and the publish
                        self.counts[topic] = self.counts.get(topic, 0) + 1
            except bag_io.BagError as exc:
                raise StartupError(str(exc)) from None
            passes += 1
            if not self._another_pass(t0_bag is not None):
                break
        self._finish(passes)

    def _another_pass(self, played_something: bool) -> bool:
        """At the end of a pass: start over? (`loop` as it is now; never for an empty bag)"""
        return bool(self._p['loop']) and played_something

    def _finish(self, passes: int) -> None:
        # Reliable delivery of the tail to the subscribers before the publishers go away.
        deadline = time.monotonic() + 2.0
        for pub in self._pubs.values():
            left = deadline - time.monotonic()
            if left > 0.0 and self.context.ok() and pub.get_subscription_count() > 0:
                pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        total = sum(self.counts.values())
        self.get_logger().info(f'replayed {total} messages ({passes} pass'
                               f'{"es" if passes != 1 else ""}): ' + ', '.join(
                                   f'{t} {n}' for t, n in sorted(self.counts.items())))


def main(args=None) -> int:
    # The playback is the node's own loop (it spins the executor between messages): run_node's
    # main_loop, no Executor.spin override.
    return run_node(ReplayNode, args, main_loop=lambda node, executor: node.play(executor))


if __name__ == '__main__':
    sys.exit(main())
