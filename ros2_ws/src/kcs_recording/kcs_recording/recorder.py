"""`ros2 run kcs_recording recorder`: record the graph's topics into a rosbag2 folder (MCAP storage).

    ros2 run kcs_recording recorder --ros-args -p output:=runs/NAME [-p "topics:=['/kcs/*','/clock']"]

Records every topic that `topics` matches (default: every /kcs topic and /clock). The topics
of the project (messages.py) are subscribed at start, so nothing they publish after the
recorder is up is lost; others are discovered by polling the graph every 0.5 s (steady
clock). Messages are received as CDR bytes (raw subscriptions) and written unchanged, as they
arrive, with rosbags' MCAP writer; the kcs_interfaces definitions are registered in the
typestore so that the MCAP holds their schemas. QoS follows the publishers: the latched
/kcs/path is taken TRANSIENT_LOCAL, the streams RELIABLE with a deep history (1000) so that a
lockstep run at hundreds of messages per second loses nothing (the QoS profiles are
kcs_common.node_utils', one definition).

Bag timestamps (`timestamps:=sim`, the default): the simulation time a message belongs to: its
own stamp (header, Clock) when that is simulation time, else the latest simulation time known
(/clock, advanced by the stamps of /kcs/state), 0 before any; a clock that goes back (simulator
reset) does not send the bag back (see bag_io.LogClock and docs/recording.md).
`timestamps:=receive` logs the wall time of receipt instead.

Namespaces (several ships in one graph, `--ros-args -r __ns:=/ship1`): a recorder in a
namespace records that namespace's topics under their root names (`/ship1/kcs/state` is
written as `/kcs/state`), so that a ship's bag reads, replays and compares like any other;
`topics` patterns are matched against those root names. A topic outside the namespace is
recorded only when `topics` names it exactly (the default's global /clock).

`~/status` (std_srvs/Trigger) answers with JSON: the output folder and, per subscribed topic,
the messages written (`count`), the stamp of the last one (`last_stamp_ns`, null without a
stamp) and the publishers matched (`publishers`), so that a test or a scenario runner can wait
until the recorder listens before starting, and until it has everything before stopping.

The bag is closed properly on SIGINT and SIGTERM (rclpy turns both into a clean shutdown of
the spin; `close()` then finishes the MCAP and metadata.yaml with those signals blocked) and
when a callback fails. An existing or unwritable destination is refused at start (exit 2).
Publishes nothing.
"""
from __future__ import annotations

import fnmatch
import functools
import importlib
import json
import signal
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional

from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_srvs.srv import Trigger

from kcs_interfaces.msg import ShipState

from kcs_recording import bag_io
from kcs_common import messages as m
from kcs_common.node_utils import (QOS_HISTORY, QOS_LATCHED, QOS_STREAM, ParamSpec, StartupError,
                                declare_parameters, qos_like, run_node)

#: Topics of the project with their types: subscribed at start (no discovery delay).
KNOWN_TOPICS = {
    m.TOPIC_CLOCK: 'rosgraph_msgs/msg/Clock',
    m.TOPIC_STATE: 'kcs_interfaces/msg/ShipState',
    m.TOPIC_ODOM: 'nav_msgs/msg/Odometry',
    m.TOPIC_RUDDER: 'kcs_interfaces/msg/RudderCommand',
    m.TOPIC_WIND: 'kcs_interfaces/msg/Wind',
    m.TOPIC_CURRENT: 'kcs_interfaces/msg/Current',
    m.TOPIC_SEA_STATE: 'kcs_interfaces/msg/SeaState',
    m.TOPIC_PATH: 'kcs_interfaces/msg/WaypointPath',
    m.TOPIC_GUIDANCE: 'kcs_interfaces/msg/GuidanceStatus',
}
LATCHED_TOPICS = (m.TOPIC_PATH, m.TOPIC_SEA_STATE)
#: Published TRANSIENT_LOCAL with a deep history (kcs_common.node_utils.QOS_HISTORY): subscribed
#: the same way, so that a recorder matched a moment late still gets the whole run. (DDS
#: matches a writer and a reader separately: a volatile reader may drop what the writer sent
#: between the two, so waiting for the writer's subscriber count is not enough.)
HISTORY_TOPICS = (m.TOPIC_CLOCK, m.TOPIC_STATE, m.TOPIC_RUDDER, m.TOPIC_ODOM) + m.STATUS_TOPICS
#: Stamped with simulation time from step 0 on: a stamp of 0 there is t = 0 (bag_io.LogClock).
SIM_STAMPED_TOPICS = (m.TOPIC_CLOCK, m.TOPIC_STATE, m.TOPIC_RUDDER, m.TOPIC_ODOM) + m.STATUS_TOPICS
DISCOVERY_PERIOD_S = 0.5
#: Wall seconds between two MCAP chunks written to disk: what a SIGKILL can cost at most.
FLUSH_PERIOD_S = 0.5
#: Reader depth of latched topics: a path replaced twice in a row is not overwritten unread.
LATCHED_DEPTH = 10
DEFAULT_TOPICS = ['/kcs/*', m.TOPIC_CLOCK]

PARAMS = [
    ParamSpec('output', '', 'rosbag2 folder to create (must not exist), e.g. runs/ellipse_calm_pd',
              read_only=True,
              check=lambda v: None if v.strip() else 'is required (-p output:=runs/NAME)'),
    ParamSpec('topics', DEFAULT_TOPICS, 'Topics to record: exact names or shell patterns '
              "('/kcs/*' = every topic below /kcs)", read_only=True,
              check=lambda v: None if isinstance(v, list) and v and all(
                  isinstance(t, str) and t.startswith('/') for t in v)
              else 'must be a non-empty list of topic names or patterns starting with /'),
    ParamSpec('timestamps', 'sim', 'Bag timestamps: sim = simulation time (/clock); '
              'receive = wall time of receipt', choices=('sim', 'receive'), read_only=True),
]


def msg_class(msgtype: str):
    """Python message class for a type name ``pkg/msg/Name``."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _bag_qos(profile) -> 'object':
    """rosbags Qos of an rclpy QoSProfile (the enum values of both follow rmw)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def t(duration) -> QosTime:
        sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
        return QosTime(sec, nsec)

    return Qos(history=QosHistory(int(profile.history)), depth=int(profile.depth),
               reliability=QosReliability(int(profile.reliability)),
               durability=QosDurability(int(profile.durability)),
               deadline=t(profile.deadline), lifespan=t(profile.lifespan),
               liveliness=QosLiveliness(int(profile.liveliness)),
               liveliness_lease_duration=t(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class RecorderNode(Node):
    """Raw subscriptions -> rosbags MCAP writer."""

    def __init__(self) -> None:
        super().__init__('recorder')
        p = declare_parameters(self, PARAMS)
        self._patterns: List[str] = list(p['topics'])
        self._ns = self.get_namespace().rstrip('/')   # '' in the root namespace
        self._sim_time = p['timestamps'] == 'sim'
        out = Path(p['output']).expanduser()
        if out.exists():
            raise StartupError(f"output '{out}' exists: a recording is never overwritten; "
                               'choose another name or remove it')
        try:
            self.typestore = bag_io.project_typestore()
        except bag_io.TypestoreError as exc:
            raise StartupError(str(exc)) from None
        self.clock_log = bag_io.LogClock()
        #: restarts of the simulation in the recorded states, by the rule the reader uses
        self.restarts = bag_io.RestartCounter()
        self.counts: Dict[str, int] = {}
        self._subs: Dict[str, object] = {}
        self._sub_qos: Dict[str, QoSProfile] = {}
        self._types: Dict[str, str] = {}
        self._conns: Dict[str, object] = {}
        self._skipped: Dict[str, str] = {}
        self._stamped: Dict[str, bool] = {}
        self._last_stamp: Dict[str, Optional[int]] = {}
        self.writer = None
        self._closed = False
        self._flush_broken = False
        self._out = out
        self._open_writer(out)
        try:
            for topic, msgtype in KNOWN_TOPICS.items():
                if self._wanted(topic):
                    self._subscribe(topic, msgtype, self._default_qos(topic))
            self._discover()
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(DISCOVERY_PERIOD_S, self._discover, clock=steady)
            self.create_timer(FLUSH_PERIOD_S, self._flush_chunk, clock=steady)
            self.create_service(Trigger, '~/status', self._on_status)
        except BaseException:
            self.close()
            raise
        self.get_logger().info(f"recording {self._patterns} of namespace '{self._ns or '/'}' "
                               f"into '{out}' "
                               f"(timestamps: {p['timestamps']})")

    # --- set-up ----------------------------------------------------------------------
    def _open_writer(self, out: Path) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

        try:
            writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
            writer.open()
        except (WriterError, OSError) as exc:
            raise StartupError(f"output '{out}' cannot be written: {exc}") from None
        self.writer = writer

    def _wanted(self, topic: str) -> bool:
        return any(fnmatch.fnmatchcase(topic, pat) for pat in self._patterns)

    def _graph_name(self, topic: str) -> str:
        """The graph's name of a recorded (root) name: in this node's namespace, but /clock."""
        return topic if not self._ns or topic == m.TOPIC_CLOCK else self._ns + topic

    def _local_name(self, graph_topic: str) -> Optional[str]:
        """The recorded name of a graph topic: its namespace stripped; None when it is outside
        the namespace and not named exactly in `topics`."""
        if not self._ns:
            return graph_topic
        if graph_topic.startswith(self._ns + '/'):
            return graph_topic[len(self._ns):]
        return graph_topic if graph_topic in self._patterns else None

    @staticmethod
    def _default_qos(topic: str) -> QoSProfile:
        """The graph's own QoS of a project topic (kcs_common.node_utils), deep for a reader."""
        if topic in HISTORY_TOPICS:
            return QOS_HISTORY
        if topic in LATCHED_TOPICS:
            return qos_like(QOS_LATCHED, depth=LATCHED_DEPTH)
        return QOS_STREAM

    def _adapted_qos(self, topic: str) -> Optional[QoSProfile]:
        """QoS that matches every current publisher of ``topic`` (None if there is none)."""
        infos = self.get_publishers_info_by_topic(self._graph_name(topic))
        if not infos:
            return None
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                      for i in infos)
        if latched:
            qos = QOS_HISTORY if topic in HISTORY_TOPICS else qos_like(QOS_LATCHED,
                                                                      depth=LATCHED_DEPTH)
        else:
            qos = QOS_STREAM
        return qos if reliable else qos_like(qos, reliability=ReliabilityPolicy.BEST_EFFORT)

    def _subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> None:
        try:
            cls = msg_class(msgtype)
            bag_io.ensure_type(self.typestore, msgtype)
        except (ImportError, AttributeError, ValueError, LookupError) as exc:
            if self._skipped.get(topic) != msgtype:
                self._skipped[topic] = msgtype
                self.get_logger().warning(f'not recording {topic} ({msgtype}): {exc}')
            return
        old = self._subs.pop(topic, None)
        if old is not None:
            self.destroy_subscription(old)
        self._types[topic] = msgtype
        self._stamped[topic] = bag_io.has_leading_stamp(self.typestore, msgtype)
        self._sub_qos[topic] = qos
        self._subs[topic] = self.create_subscription(
            cls, self._graph_name(topic), functools.partial(self._on_raw, topic), qos, raw=True)

    def _discover(self) -> None:
        """Subscribe to new matching topics; adapt QoS to publishers a subscription misses."""
        for graph_topic, types in self.get_topic_names_and_types():
            topic = self._local_name(graph_topic)
            if topic is None or not self._wanted(topic) or not types:
                continue
            msgtype = types[0]
            if topic not in self._subs:
                if len(types) > 1:
                    self.get_logger().warning(f'{topic} has several types {types}; '
                                              f'recording {msgtype}')
                qos = self._adapted_qos(topic)
                if qos is not None:
                    self._subscribe(topic, msgtype, qos)
                continue
            if msgtype != self._types[topic]:
                continue
            have, need = self._sub_qos[topic], self._adapted_qos(topic)
            if need is None:
                continue
            if (have.reliability == ReliabilityPolicy.RELIABLE
                    and need.reliability != ReliabilityPolicy.RELIABLE) or \
                    (have.durability == DurabilityPolicy.TRANSIENT_LOCAL
                     and need.durability != DurabilityPolicy.TRANSIENT_LOCAL):
                self.get_logger().info(f'{topic}: resubscribing with the publishers\' QoS')
                self._subscribe(topic, msgtype, need)

    # --- recording -------------------------------------------------------------------
    def _connection(self, topic: str):
        conn = self._conns.get(topic)
        if conn is None:
            qos = [_bag_qos(i.qos_profile)
                   for i in self.get_publishers_info_by_topic(self._graph_name(topic))]
            conn = self.writer.add_connection(topic, self._types[topic],
                                              typestore=self.typestore,
                                              offered_qos_profiles=qos)
            self._conns[topic] = conn
        return conn

    def _on_message(self, topic: str, data: bytes) -> None:
        if self._closed:
            return
        own_ns = None
        if self._stamped.get(topic):
            try:
                own_ns = bag_io.cdr_time_ns(data)
            except ValueError:
                own_ns = None
        if self._sim_time:
            if own_ns is not None and topic == m.TOPIC_CLOCK:
                self.clock_log.on_clock(own_ns)
            elif own_ns is not None and topic == m.TOPIC_STATE:
                self.clock_log.on_sim_stamp(own_ns)
            stamp_ns = self.clock_log.stamp_ns(own_ns, zero_is_time=topic in SIM_STAMPED_TOPICS)
        else:
            stamp_ns = time.time_ns()
        self.writer.write(self._connection(topic), stamp_ns, data)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self._last_stamp[topic] = own_ns
        if topic == m.TOPIC_STATE and self._types.get(topic) == bag_io.SHIP_STATE_TYPE:
            self.restarts.on_state(deserialize_message(data, ShipState))

    def _flush_chunk(self) -> None:
        """Close the pending MCAP chunk and write it to disk (the timer, every FLUSH_PERIOD_S).

        rosbags' MCAP writer closes a chunk only at 1 MiB (minutes of a run) and has no public
        flush: a recorder killed with SIGKILL would leave a 0-byte file. This reaches into it
        (``Writer.storage``: ``close_chunk()``, ``bio``), as of rosbags 0.10/0.11; if a later
        version changes them, the AttributeError is logged once and chunks stay at 1 MiB
        (everything still recorded, only less of it survives a SIGKILL).
        """
        storage = getattr(self.writer, 'storage', None)
        if self._closed or storage is None or self._flush_broken:
            return
        try:
            if storage.chunk.bio.tell():
                storage.close_chunk()
                storage.bio.flush()
        except AttributeError as exc:
            self._flush_broken = True
            self.get_logger().warning(f'cannot flush MCAP chunks with this rosbags ({exc}): '
                                      'a SIGKILL loses up to 1 MiB of the recording')

    def status(self) -> dict:
        """Output folder and, per subscribed topic: messages written, the last one's stamp,
        and the publishers matched to the recorder's subscription."""
        topics = {}
        for topic, sub in sorted(self._subs.items()):
            try:
                matched = sub.get_publisher_count()
            except Exception:
                matched = 0
            topics[topic] = {'count': self.counts.get(topic, 0),
                             'last_stamp_ns': self._last_stamp.get(topic),
                             'publishers': matched}
        return {'output': str(self._out), 'messages': sum(self.counts.values()),
                'topics': topics}

    def _on_status(self, request, response):
        response.success = not self._closed
        response.message = json.dumps(self.status())
        return response

    def _take_pending(self) -> list:
        """Take what every subscription holds: [(received ns, topic, CDR bytes)].

        Not a public rclpy API: rclpy has no public "take" on a Subscription. This is the call
        its own executor makes (rclpy/executors.py, ``_take_subscription``:
        ``sub.handle.take_message(sub.msg_type, sub.raw)``); taking the backlog in one callback
        spares an executor cycle per message, which a lockstep run at hundreds of steps per
        second needs. If a later rclpy renames or changes it, the call raises, the loop below
        stops, and every message still comes through its own callback (slower, none lost).
        """
        pending = []
        for topic, sub in self._subs.items():
            while True:
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, True)
                except Exception:  # destroyed, or the context is gone: nothing more to take
                    break
                if taken is None:
                    break
                data, info = taken
                pending.append((info.get('received_timestamp', 0), topic, data))
        return pending

    def _on_raw(self, topic: str, data: bytes, info) -> None:
        """Subscription callback: write this message and all others waiting, in arrival order.

        Taking the whole backlog at each wake-up spares the executor a cycle per message (the
        recorder keeps up with a lockstep run) and keeps the order across topics.
        """
        batch = [(info.get('received_timestamp', 0), topic, data)] + self._take_pending()
        batch.sort(key=lambda item: item[0])    # stable: ties stay in the order taken
        for _, t, d in batch:
            self._on_message(t, d)

    def _drain(self) -> None:
        """At shutdown: write what was received but not handed over by the spin yet."""
        pending = sorted(self._take_pending(), key=lambda item: item[0])
        for _, topic, data in pending:
            self._on_message(topic, data)
        if pending:
            print(f'[recorder] {len(pending)} messages taken at shutdown', flush=True)

    def summary(self) -> str:
        """Messages per topic, one line each."""
        total = sum(self.counts.values())
        lines = [f"recorded {total} messages into '{self._out}':"]
        lines += [f'  {topic}: {n}' for topic, n in sorted(self.counts.items())]
        if self.restarts.restarts:
            # Counted as bag_io.read_run and compare count them. A recorder started during a
            # run also gets the publishers' history (up to QOS_HISTORY's depth), which may
            # reach back over a reset into the run before.
            lines.append(f'  (the simulation restarted {self.restarts.restarts} time(s) in the '
                         'recorded states, the publishers\' history included; compare uses '
                         'the part after the last)')
        return '\n'.join(lines)

    def close(self) -> None:
        """Finish the MCAP file and metadata.yaml (idempotent; SIGINT/SIGTERM held off)."""
        if self._closed or self.writer is None:
            self._closed = True
            return
        # A second Ctrl-C or a SIGTERM must not cut the file short: held off while it is
        # finished, then the thread's mask is put back (a signal that came meanwhile is
        # delivered then). Left blocked, the mask was inherited by every process this one
        # started afterwards: a test that closed a recorder in-process left later node
        # processes deaf to SIGINT and SIGTERM.
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            try:
                self._drain()
            finally:
                self._closed = True
                self.writer.close()
        finally:
            self.writer = None
            print(self.summary(), flush=True)
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)


class _RecorderExecutor(SingleThreadedExecutor):
    """Ends its spin quietly when the context was shut down under it (rclpy's SIGTERM handler
    may do that while a wait set is being built, which raises RCLError instead of
    ExternalShutdownException)."""

    def spin_once(self, timeout_sec=None) -> None:
        try:
            super().spin_once(timeout_sec)
        except Exception:
            if self.context.ok():
                raise


def main(args=None) -> int:
    return run_node(RecorderNode, args, executor_factory=_RecorderExecutor)


if __name__ == '__main__':
    sys.exit(main())
