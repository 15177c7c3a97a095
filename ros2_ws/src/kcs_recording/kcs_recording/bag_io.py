"""Recordings of the graph as rosbag2 folders with MCAP storage (pure helpers, no rclpy).

Shared by the recorder and replay nodes, the comparison of recordings and the tests:

- `project_typestore()`: the rosbags ROS 2 Jazzy typestore with the project's own messages
  (kcs_interfaces) registered from their installed ``share/<pkg>/msg/*.msg`` files, found through
  the ament index (AMENT_PREFIX_PATH); `ensure_type()` adds another package's messages on demand.
  The writer takes the message definitions and RIHS01 type hashes from it, so that the MCAP
  carries the schemas (Foxglove, the mcap tools and `ros2 bag` decode without our packages).
- `cdr_time_ns()` and `LogClock`: the bag timestamp rule of the recorder (see docs/recording.md):
  a message is logged at the simulation time it belongs to: its own stamp (header or Clock) when
  that is simulation time, else the latest simulation time known when it arrives (/clock,
  advanced by the stamps of /kcs/state), 0 before any; a simulator reset that sends the clock
  back does not send the bag back (the timeline continues from where it was).
- `open_bag()` checks that a path is a finished rosbag2 MCAP recording of the graph and raises
  `BagError` naming the file otherwise; `iter_raw()` yields its messages in bag-time order.
- `read_run(bag)` -> `RunData`: the ship state stream, the planned path and the guidance status
  streams as numpy arrays (full-scale SI as in the messages, plus prime-II positions in L).
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from kcs_common import messages as m
from kcs_common.config_io import quote
from kcs_common.share import share_file

#: The project's interface package: its messages are always registered.
PROJECT_PACKAGES = ('kcs_interfaces',)
#: Topic name prefix of the graph: a recording must hold at least one such topic.
GRAPH_PREFIX = '/kcs'
SHIP_STATE_TYPE = 'kcs_interfaces/msg/ShipState'
GUIDANCE_STATUS_TYPE = 'kcs_interfaces/msg/GuidanceStatus'
WAYPOINT_PATH_TYPE = 'kcs_interfaces/msg/WaypointPath'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'


class BagError(ValueError):
    """A recording cannot be used (missing, unfinished, truncated or foreign); names the file."""


class TypestoreError(LookupError):
    """A message type's definition cannot be found in the ament index."""


# --- message definitions -----------------------------------------------------------------
def package_msg_dir(package: str) -> Path:
    """``share/<package>/msg`` of the installed package; TypestoreError if it has none."""
    found = share_file(package, 'msg')
    if found is not None and found.is_dir():
        return found
    raise TypestoreError(
        f"no message definitions of '{package}' under AMENT_PREFIX_PATH="
        f"{os.environ.get('AMENT_PREFIX_PATH', '')!r} (source env.sh or install/setup.bash)")


def package_types(package: str) -> dict:
    """rosbags type dictionary of every ``.msg`` of ``package`` (from the ament index)."""
    from rosbags.typesys import get_types_from_msg

    types: dict = {}
    for path in sorted(package_msg_dir(package).glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
    return types


def ensure_type(typestore, msgtype: str, _visiting: Optional[set] = None) -> None:
    """Register ``msgtype`` (``pkg/msg/Name``) and the types it uses in ``typestore`` if missing.

    Loads every message of the type's package from the ament index, after the packages those
    messages refer to. Raises TypestoreError when a definition cannot be found.
    """
    if msgtype in typestore.fielddefs:
        return
    visiting = set() if _visiting is None else _visiting
    package = msgtype.split('/', 1)[0]
    if package in visiting:
        return
    visiting.add(package)
    types = package_types(package)
    if msgtype not in types:
        raise TypestoreError(f"'{msgtype}' is not among the messages of '{package}'")
    for _, fields in types.values():
        for _, desc in fields:
            for dep in _referenced_types(desc):
                if dep not in types:
                    ensure_type(typestore, dep, visiting)
    typestore.register(types)


def _referenced_types(desc) -> List[str]:
    """Message type names a rosbags field description refers to."""
    from rosbags.typesys.store import Nodetype

    kind, rest = desc
    if kind == Nodetype.NAME:
        return [rest]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _referenced_types(rest[0])
    return []


def project_typestore(extra_types: Sequence[str] = ()):
    """rosbags typestore: ROS 2 Jazzy standard messages + the project's (+ ``extra_types``)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    for package in PROJECT_PACKAGES:
        store.register(package_types(package))
    for name in extra_types:
        ensure_type(store, name)
    return store


# --- bag timestamps -----------------------------------------------------------------------
def cdr_time_ns(data: bytes) -> int:
    """Nanoseconds of the builtin_interfaces/Time that opens a CDR message (Header, Clock).

    The first field of std_msgs/Header and of rosgraph_msgs/Clock is a Time (int32 sec,
    uint32 nanosec) right after the 4-byte encapsulation header. ValueError if too short.
    """
    if len(data) < 12:
        raise ValueError(f'CDR message of {len(data)} bytes holds no time stamp')
    little = data[1] & 1   # encapsulation kind: 0x00 0x01 = CDR little endian
    sec, nanosec = struct.unpack_from('<iI' if little else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def has_leading_stamp(typestore, msgtype: str) -> bool:
    """True if messages of ``msgtype`` open with a Time (a std_msgs/Header, or Clock's clock)."""
    from rosbags.typesys.store import Nodetype

    fields = typestore.fielddefs[msgtype][1]
    if not fields:
        return False
    kind, name = fields[0][1]
    return kind == Nodetype.NAME and name in ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time')


class LogClock:
    """Bag timestamps [ns]: the simulation time each message belongs to.

    * A message that carries a stamp (header or Clock) is logged at that stamp when it is
      simulation time: ``0 < stamp < SIM_STAMP_LIMIT_NS``. Larger stamps are wall time (a node
      without use_sim_time) and 0 is an unset header: those, and messages without a stamp, are
      logged at the latest simulation time known (0 before any). For the topics whose stamps
      are simulation time from step 0 on (``zero_is_time``: the ship state, the commands, the
      controllers' status, /clock) a stamp of 0 is the start of the run, not an unset header:
      the first state of a burst taken after later /clock messages still goes to t = 0.
    * The simulation time known is advanced by /clock (``on_clock``) and by the stamps of
      /kcs/state (``on_sim_stamp``; the simulator stamps it with the time it also sends on
      /clock, and the two topics may be taken in either order).
    * When /clock goes back (simulator reset) an offset keeps the bag timeline monotonic: it
      continues from where it was.
    """

    #: Stamps at or above this (1e9 s, about 31.7 years) are taken as wall time.
    SIM_STAMP_LIMIT_NS = 10**18

    def __init__(self) -> None:
        self.offset_ns = 0
        self.sim_ns: Optional[int] = None
        self.last_clock_ns: Optional[int] = None
        self.resets = 0

    def _is_sim(self, t_ns: Optional[int]) -> bool:
        return t_ns is not None and 0 < t_ns < self.SIM_STAMP_LIMIT_NS

    def on_clock(self, t_ns: int) -> None:
        """A /clock message of ``t_ns``."""
        if self.last_clock_ns is not None and t_ns < self.last_clock_ns:
            self.offset_ns += (self.sim_ns or 0) - t_ns
            self.sim_ns = t_ns
            self.resets += 1
        else:
            self.sim_ns = t_ns if self.sim_ns is None else max(self.sim_ns, t_ns)
        self.last_clock_ns = t_ns

    def on_sim_stamp(self, t_ns: int) -> None:
        """The header stamp of a message of the simulation-time owner (/kcs/state)."""
        if self._is_sim(t_ns):
            self.sim_ns = t_ns if self.sim_ns is None else max(self.sim_ns, t_ns)

    def now_ns(self) -> int:
        """The latest simulation time known, on the bag timeline."""
        return 0 if self.sim_ns is None else self.offset_ns + self.sim_ns

    def stamp_ns(self, own_ns: Optional[int], zero_is_time: bool = False) -> int:
        """Bag timestamp of a message whose own stamp is ``own_ns`` (None: it has none);
        ``zero_is_time``: a stamp of 0 is simulation time 0 (see the class docstring)."""
        if self._is_sim(own_ns) or (zero_is_time and own_ns == 0):
            return self.offset_ns + own_ns
        return self.now_ns()


# --- opening recordings ---------------------------------------------------------------------
@dataclass
class BagInfo:
    """What `open_bag` found: the folder, its storage file(s), topics, types and counts."""

    path: Path
    files: List[Path]
    topic_types: Dict[str, str]
    topic_counts: Dict[str, int]
    start_ns: int
    duration_ns: int
    custom_data: Dict[str, str] = field(default_factory=dict)


def _metadata(path: Path) -> dict:
    import yaml

    meta_path = path / 'metadata.yaml'
    if not meta_path.is_file():
        mcaps = sorted(path.glob('*.mcap'))
        if mcaps:
            raise BagError(f'{meta_path}: missing: the recording in {mcaps[0]} was not finished '
                           '(the recorder was killed before closing it; `ros2 run kcs_recording recover '
                           f'{path}` keeps its complete chunks)')
        raise BagError(f'{path}: not a rosbag2 folder (no metadata.yaml)')
    try:
        meta = yaml.safe_load(meta_path.read_text())
        info = meta['rosbag2_bagfile_information']
        _ = info['relative_file_paths'], info['topics_with_message_count']
    except Exception as exc:  # YAML errors, wrong structure
        raise BagError(f'{meta_path}: not rosbag2 metadata ({type(exc).__name__}: '
                       f'{quote(str(exc), 200)})') from None
    files = info['relative_file_paths']
    if not isinstance(files, list) or not all(isinstance(f, str) and f for f in files):
        raise BagError(f'{meta_path}: relative_file_paths must be a list of file names, got '
                       f'{quote(files, 120)}')
    return info


def type_mismatches(info: 'BagInfo') -> List[str]:
    """'topic: recorded as X, the project publishes Y' for every project topic
    (kcs_common.messages.TOPIC_TYPES) recorded with another type than the project's."""
    return [f'{topic}: recorded as {quote(msgtype, 80)}, the project publishes '
            f'{m.TOPIC_TYPES[topic]}'
            for topic, msgtype in sorted(info.topic_types.items())
            if topic in m.TOPIC_TYPES and msgtype != m.TOPIC_TYPES[topic]]


def open_bag(bag_path) -> BagInfo:
    """Check that ``bag_path`` is a finished rosbag2 MCAP recording with /kcs topics.

    Reads the metadata and the MCAP summary (which a truncated file lacks). Raises BagError
    naming the file for a missing path, a plain file, another storage, a truncated or unfinished
    recording, or one without any /kcs topic.
    """
    from rosbags.rosbag2 import Reader

    path = Path(bag_path)
    if not path.exists():
        raise BagError(f'{path}: no such recording')
    if not path.is_dir():
        raise BagError(f'{path}: not a rosbag2 folder (a recording is a folder with '
                       'metadata.yaml and an .mcap file)')
    info = _metadata(path)
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        raise BagError(f'{path / "metadata.yaml"}: storage {storage!r} is not MCAP')
    files = [path / Path(f).name for f in info['relative_file_paths']]
    for f in files:
        if not f.is_file():
            raise BagError(f'{f}: missing (named in {path / "metadata.yaml"})')
    try:
        with Reader(path) as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            counts: Dict[str, int] = {}
            for c in reader.connections:
                counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
            start_ns = reader.start_time if reader.message_count else 0
            duration_ns = max(0, reader.duration - 1) if reader.message_count else 0
    except Exception as exc:  # rosbags ReaderError, struct errors of a cut file, ...
        raise BagError(f'{files[0] if files else path}: unreadable MCAP recording '
                       f'(truncated or corrupt): {exc}') from None
    if not any(t.startswith(GRAPH_PREFIX + '/') for t in types):
        raise BagError(f'{path}: no {GRAPH_PREFIX} topics recorded (topics: {sorted(types)})')
    return BagInfo(path=path, files=files, topic_types=types, topic_counts=counts,
                   start_ns=start_ns, duration_ns=duration_ns,
                   custom_data=dict(info.get('custom_data') or {}))


def iter_raw(bag_path, topics: Optional[Sequence[str]] = None
             ) -> Iterator[Tuple[str, str, int, bytes]]:
    """(topic, msgtype, bag timestamp ns, CDR bytes) in bag-time order (ties: written order).

    Raises BagError (naming the file) when the storage turns out to be corrupt while reading.
    """
    from rosbags.rosbag2 import Reader

    info = open_bag(bag_path)
    try:
        with Reader(info.path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            if not conns:
                return
            for conn, stamp_ns, data in reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, stamp_ns, bytes(data)
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f'{info.files[0]}: corrupt MCAP data: {exc}') from None


# --- reading a run into arrays ----------------------------------------------------------------
_STATE_FLOATS = ('x_north_m', 'y_east_m', 'heading_rad', 'surge_mps', 'sway_mps',
                 'yaw_rate_radps', 'speed_mps', 'drift_angle_rad', 'rudder_angle_rad',
                 'rudder_command_rad', 'wind_speed_mps', 'wind_from_rad')
_STATE_INTS = ('rejected_commands', 'command_timeouts')
_STATUS_FLOATS = ('desired_heading_rad', 'cross_track_error_m', 'along_track_m',
                  'course_error_rad', 'distance_to_waypoint_m', 'ilos_integral_m')


@dataclass
class StateSeries:
    """The /kcs/state stream, one row per state (re-offered duplicates dropped).

    time_s: header stamp = simulation time [s]; bag_time_s: bag timestamp [s]; step: index k;
    state_nd (T, 7): prime-II state [u, v, r, x_L, y_L, psi, delta] (`messages.state_nd_from_msg`);
    the other arrays are the ShipState fields of the same name (SI, NED); controller: the source
    whose command was applied (object array of str).
    """

    time_s: np.ndarray
    bag_time_s: np.ndarray
    step: np.ndarray
    state_nd: np.ndarray
    controller: np.ndarray
    x_north_m: np.ndarray
    y_east_m: np.ndarray
    heading_rad: np.ndarray
    surge_mps: np.ndarray
    sway_mps: np.ndarray
    yaw_rate_radps: np.ndarray
    speed_mps: np.ndarray
    drift_angle_rad: np.ndarray
    rudder_angle_rad: np.ndarray
    rudder_command_rad: np.ndarray
    wind_speed_mps: np.ndarray
    wind_from_rad: np.ndarray
    rejected_commands: np.ndarray
    command_timeouts: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    @property
    def x_L(self) -> np.ndarray:
        """North position [L]."""
        return self.state_nd[:, 3]

    @property
    def y_L(self) -> np.ndarray:
        """East position [L]."""
        return self.state_nd[:, 4]


@dataclass
class StatusSeries:
    """A GuidanceStatus stream (ILOS guidance or the agent's status), one row per message."""

    time_s: np.ndarray
    bag_time_s: np.ndarray
    step: np.ndarray
    desired_heading_rad: np.ndarray
    cross_track_error_m: np.ndarray
    along_track_m: np.ndarray
    course_error_rad: np.ndarray
    distance_to_waypoint_m: np.ndarray
    ilos_integral_m: np.ndarray
    active_waypoint_index: np.ndarray
    finished: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)


@dataclass
class PathData:
    """The planned path of /kcs/path (the last message): start and waypoints [L, NED]."""

    name: str
    start_L: np.ndarray
    waypoints_L: np.ndarray


@dataclass
class RunData:
    """One recording as arrays; see `read_run`."""

    bag: Path
    topic_types: Dict[str, str]
    topic_counts: Dict[str, int]
    state: StateSeries
    path: Optional[PathData]
    status: Dict[str, StatusSeries]
    repeated_states: int
    resets: List[int]
    custom_data: Dict[str, str]

    @property
    def guidance(self) -> Optional[StatusSeries]:
        """The ILOS guidance status (/kcs/guidance) if recorded."""
        return self.status.get(m.TOPIC_GUIDANCE)


def _state_series(rows: list, bag_ns: list) -> StateSeries:
    cols = {name: np.array([getattr(r, name) for r in rows], dtype=float)
            for name in _STATE_FLOATS}
    cols.update({name: np.array([getattr(r, name) for r in rows], dtype=np.int64)
                 for name in _STATE_INTS})
    state_nd = np.array([m.state_nd_from_msg(r) for r in rows], dtype=float).reshape(-1, 7)
    return StateSeries(
        time_s=np.array([m.stamp_to_seconds(r.header.stamp) for r in rows], dtype=float),
        bag_time_s=np.array(bag_ns, dtype=np.int64) * 1e-9,
        step=np.array([r.step for r in rows], dtype=np.int64),
        state_nd=state_nd,
        controller=np.array([r.controller for r in rows], dtype=object),
        **cols)


def _status_series(rows: list, bag_ns: list) -> StatusSeries:
    cols = {name: np.array([getattr(r, name) for r in rows], dtype=float)
            for name in _STATUS_FLOATS}
    return StatusSeries(
        time_s=np.array([m.stamp_to_seconds(r.header.stamp) for r in rows], dtype=float),
        bag_time_s=np.array(bag_ns, dtype=np.int64) * 1e-9,
        step=np.array([r.step for r in rows], dtype=np.int64),
        active_waypoint_index=np.array([r.active_waypoint_index for r in rows], dtype=np.int64),
        finished=np.array([bool(r.finished) for r in rows], dtype=bool),
        **cols)


def _same_state(a, b) -> bool:
    """Two ShipState messages of the same step, stamp and pose: a re-offer, not a reset."""
    return (a.step == b.step and a.header.stamp.sec == b.header.stamp.sec
            and a.header.stamp.nanosec == b.header.stamp.nanosec
            and (a.x_north_m, a.y_east_m, a.heading_rad, a.surge_mps)
            == (b.x_north_m, b.y_east_m, b.heading_rad, b.surge_mps))


class RestartCounter:
    """The one rule of a simulation restart in a stream of ShipState messages, for the reader
    of a bag and the recorder alike: a state that is not a re-offer of the one before (same
    step, stamp and pose) and whose time went back or whose step did not advance. A reset at
    step 0 (the path node's, to the scenario's start) keeps time 0 but moves the ship: it
    counts, though the simulation clock did not go back."""

    def __init__(self) -> None:
        self.last = None
        self.restarts = 0
        self.reoffers = 0

    def on_state(self, msg) -> Optional[bool]:
        """None for a re-offer of the previous state, True for a restart, else False."""
        last, self.last = self.last, msg
        if last is None:
            return False
        if _same_state(last, msg):
            self.last = last
            self.reoffers += 1
            return None
        t_last = last.header.stamp.sec * 10**9 + last.header.stamp.nanosec
        t_new = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        restart = t_new < t_last or msg.step <= last.step
        self.restarts += int(restart)
        return restart


def read_run(bag_path, state_topic: str = m.TOPIC_STATE) -> RunData:
    """Read a recording of the graph into arrays.

    Decodes with the message definitions stored in the bag (no installed interfaces needed):
    the ShipState stream of ``state_topic`` (consecutive repeats of one state, which the
    lockstep simulator re-offers until a controller answers, kept once; ``resets`` lists the
    rows where the simulation restarted: time went back or the step did not advance), the
    last WaypointPath of /kcs/path (None if absent), every GuidanceStatus topic. BagError
    names the file of a missing, unfinished, truncated, foreign or state-less recording.
    """
    from rosbags.highlevel import AnyReader

    info = open_bag(bag_path)
    if info.topic_types.get(state_topic) != SHIP_STATE_TYPE:
        raise BagError(f'{info.path}: no {SHIP_STATE_TYPE} messages on {state_topic} '
                       f'(topics: {sorted(info.topic_types)})')
    states, state_ns = [], []
    status_rows: Dict[str, Tuple[list, list]] = {}
    path_msg = None
    restarts, resets = RestartCounter(), []
    try:
        with AnyReader([info.path]) as reader:
            wanted = [c for c in reader.connections
                      if c.topic == state_topic or c.msgtype in (GUIDANCE_STATUS_TYPE,)
                      or (c.topic == m.TOPIC_PATH and c.msgtype == WAYPOINT_PATH_TYPE)]
            for conn, stamp_ns, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == state_topic:
                    restart = restarts.on_state(msg)
                    if restart is None:
                        continue                     # a re-offer (counted)
                    if restart:
                        resets.append(len(states))
                    states.append(msg)
                    state_ns.append(stamp_ns)
                elif conn.msgtype == GUIDANCE_STATUS_TYPE:
                    rows, ns = status_rows.setdefault(conn.topic, ([], []))
                    rows.append(msg)
                    ns.append(stamp_ns)
                else:
                    path_msg = msg
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f'{info.files[0]}: cannot decode the recording: {exc}') from None
    if not states:
        raise BagError(f'{info.path}: no messages on {state_topic}')
    state = _state_series(states, state_ns)
    path = None
    if path_msg is not None:
        try:
            start_L, wp_L = m.waypoints_L_from_msg(path_msg)
        except ValueError as exc:
            raise BagError(f'{info.path}: bad /kcs/path message: {exc}') from None
        path = PathData(name=str(path_msg.name), start_L=start_L, waypoints_L=wp_L)
    return RunData(bag=info.path, topic_types=info.topic_types, topic_counts=info.topic_counts,
                   state=state, path=path,
                   status={t: _status_series(r, ns) for t, (r, ns) in status_rows.items()},
                   repeated_states=restarts.reoffers, resets=resets, custom_data=info.custom_data)
