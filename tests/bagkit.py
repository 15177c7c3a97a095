"""Bags for tests: write a rosbag2 MCAP folder as the recorder does, read one back, and ask a
running recorder what it wrote (its ~/status service). Shared by the test tiers."""
from __future__ import annotations

from pathlib import Path

import roskit


def type_name(msg) -> str:
    """``pkg/msg/Name`` of an rclpy message instance."""
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def write_bag(path: Path, items, latched=('/kcs/path',)) -> Path:
    """A rosbag2 MCAP folder of ``items`` = [(topic, rclpy message, bag timestamp ns)].

    Written like the recorder writes: rosbags Writer, project typestore, CDR from rclpy.
    """
    from rclpy.serialization import serialize_message
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    from rosbags.rosbag2 import StoragePlugin, Writer

    from kcs_recording.bag_io import project_typestore

    store = project_typestore()
    conns = {}
    forever = QosTime(9223372036, 854775807)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, msg, stamp_ns in items:
            if topic not in conns:
                durability = QosDurability.TRANSIENT_LOCAL if topic in latched \
                    else QosDurability.VOLATILE
                qos = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, durability,
                          forever, forever, QosLiveliness.AUTOMATIC, forever, False)
                conns[topic] = writer.add_connection(topic, type_name(msg), typestore=store,
                                                     offered_qos_profiles=[qos])
            writer.write(conns[topic], int(stamp_ns), serialize_message(msg))
    return path


#: Irregular gaps [s of simulation time] so that the replayed spacing has a pattern to keep.
GAPS_S = [0.5, 2.0, 0.5, 0.5, 4.0, 1.0, 0.5, 3.0, 0.5, 2.5, 0.5, 1.5]


def state_bag(path: Path) -> tuple:
    """A bag of /clock + /kcs/state at irregular times, and the latched path; (path, times)."""
    from kcs_interfaces.msg import ShipState
    from kcs_common import messages as m

    times = [0.0]
    for gap in GAPS_S:
        times.append(times[-1] + gap)
    items = [('/kcs/path', m.waypoint_path_msg('line', (0.0, 0.0), [[10.0, 0.0], [20.0, 0.0]]),
              0)]
    for k, t in enumerate(times):
        ns = int(round(t * 1e9))
        state = ShipState(step=k, x_north_m=100.0 * k, controller='pd')
        state.header.stamp = m.seconds_to_stamp(t)
        items += [('/clock', m.clock_msg(t), ns), ('/kcs/state', state, ns)]
    return write_bag(path, items), times


#: Replay starts once the test's subscribers matched (at most 30 s later).
START = {'wait_for_subscribers': 1, 'start_delay_s': 30.0}


def read_all(bag: Path):
    """[(topic, msgtype, timestamp_ns, decoded)] of every message, decoded with AnyReader."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            out.append((conn.topic, conn.msgtype, stamp, reader.deserialize(raw, conn.msgtype)))
    return out


def recorder_status(node, timeout_s: float = 10.0, service: str = '/recorder/status') -> dict:
    """The recorder's ``~/status`` answer (JSON) through std_srvs/Trigger (``service``: a
    namespaced recorder's, '/ship1/recorder/status')."""
    status = roskit.trigger_json(node, service, timeout_s)
    assert status is not None, f'no answer from {service}'
    return status


def wait_recorder(node, predicate, timeout_s: float = 20.0,
                  service: str = '/recorder/status') -> bool:
    """Ask the recorder's status until ``predicate(status)`` holds; False on timeout."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate(recorder_status(node, service=service)):
            return True
        roskit.wait_until(lambda: False, 0.05, executor=node.executor_)   # spin between asks
    return False


def recorder_listens(node, topics, timeout_s: float = 20.0) -> bool:
    """Wait until the recorder's subscriptions of ``topics`` each matched a publisher."""
    return wait_recorder(node, lambda st: all(
        st['topics'].get(t, {}).get('publishers', 0) >= 1 for t in topics), timeout_s)


def recorder_recorded(node, topics, timeout_s: float = 20.0) -> bool:
    """Wait until the recorder wrote at least one message of each of ``topics``.

    Unlike `recorder_listens` this holds once reached: a replay that matched, played and
    exited between two status polls still counts.
    """
    return wait_recorder(node, lambda st: all(
        st['topics'].get(t, {}).get('count', 0) >= 1 for t in topics), timeout_s)


def recorder_has(node, topic: str, stamp_ns: int, timeout_s: float = 20.0,
                 service: str = '/recorder/status') -> bool:
    """Wait until the last message the recorder wrote on ``topic`` is stamped ``stamp_ns``.

    Reliable delivery is in order: then it has every message published on ``topic`` before.
    """
    return wait_recorder(node, lambda st: st['topics'].get(topic, {}).get('last_stamp_ns')
                         == stamp_ns, timeout_s, service)


def steps_on_disk(bag: Path, topic: str = '/kcs/state') -> list:
    """The steps of the ``topic`` states that an unfinished recording holds on disk now (what
    `recover` would keep: its complete chunks); [] while the file holds none."""
    from rclpy.serialization import deserialize_message

    from kcs_interfaces.msg import ShipState
    from kcs_recording.bag_io import BagError
    from kcs_recording.recover import read_partial

    try:
        partial = read_partial(bag)
    except (BagError, ValueError, OSError):
        return []               # no file yet, or not even its header written
    return [deserialize_message(raw, ShipState).step
            for t, _, _, raw in partial.messages if t == topic]


def wait_on_disk(bag: Path, step: int, timeout_s: float = 60.0,
                 topic: str = '/kcs/state') -> bool:
    """Wait until the recording's file on disk holds the state of ``step`` (the recorder
    flushes its chunks by itself); False on timeout."""
    import time

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if step in steps_on_disk(bag, topic):
            return True
        time.sleep(0.1)   # polling a file another process writes
    return False
