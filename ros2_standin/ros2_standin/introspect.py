"""The introspection verbs of the wheel environment's `ros2` front-end (ros2_standin/frontend.py).

    ros2 node list
    ros2 topic list [-t]
    ros2 topic echo TOPIC [--once]
    ros2 topic hz TOPIC [--window N]
    ros2 param list [NODE]

Output as the real ros2cli (Jazzy) prints it, as far as it goes: `node list` and `topic list`
one sorted name a line (`-t` adds ` [pkg/msg/Type]`); `topic echo` each message as block YAML
followed by `---`; `topic hz` every second `average rate: R` and
`\\tmin: As max: Bs std dev: Cs window: N` (wall time); `param list NODE` each name indented
by two spaces. Nodes whose name starts with `_` (this front-end's own) are hidden, as ros2cli
hides them. `node list`, `topic list` and `param` ask the front-end's daemon
(ros2_standin/daemon.py, started on first use; `--no-daemon` discovers the graph here instead,
until it stays the same for 0.6 s, at most `--spin-time`).
"""
from __future__ import annotations

import importlib
import math
import sys
import time
from typing import Any, Dict, FrozenSet, List, Optional, Tuple

import yaml

DEFAULT_SPIN_S = 3.0   #: longest wait for the graph (it ends early once it stays the same)
#: Seconds to look for a named node before "Node not found".
NODE_SEARCH_S = 2.0


class _Session:
    """An rclpy context and a hidden node for one command."""

    def __init__(self) -> None:
        import rclpy

        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('_ros2_frontend', start_parameter_services=False)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=min(0.05, max(end - time.monotonic(), 0)))

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def full_node_names(node) -> List[str]:
    """'/ns/name' of every visible node of the graph, sorted (hidden `_` names left out)."""
    names = []
    for name, ns in node.get_node_names_and_namespaces():
        if name.startswith('_'):
            continue
        names.append(('/' if ns == '/' else ns + '/') + name)
    return sorted(set(names))


#: Names quiet this long, with every participant of the host accounted for: a node not among
#: them is not there (the names of a participant's last endpoints may still be in flight).
CENSUS_QUIET_S = 0.3
#: A participant of the host not seen in the graph this long after its slot appeared is taken
#: for one without nodes (a bare rclpy context, a non-ROS DDS program), not one still arriving.
NEW_PARTICIPANT_S = 10.0
#: After a participant left the host, its endpoints may stay in the graph this long (a killed
#: process: until its DDS lease runs out): the longest the count of integrated participants
#: is not trusted after a departure it did not follow.
STALE_S = 20.0
#: Fast DDS's ports (RTPS well-known ports): 7400 + 250 d + 10 + 2 s for the discovery
#: (metatraffic unicast) port of participant slot s of domain d.
_PB, _DG, _D1, _PG, _SLOTS = 7400, 250, 10, 2, 120


def discovery_slots(proc_net_udp_texts, domain_id: int) -> FrozenSet[int]:
    """Participant slots of ``domain_id`` whose discovery port is bound on this host.

    ``proc_net_udp_texts``: the texts of /proc/net/udp and /proc/net/udp6 (local address in
    the 2nd column, ``HEXIP:HEXPORT``). Every DDS participant of the domain on this machine
    (network namespace) binds one such port, whether or not it has been discovered yet.
    """
    base = _PB + _DG * int(domain_id) + _D1
    slots = set()
    for text in proc_net_udp_texts:
        for line in text.splitlines()[1:]:
            fields = line.split()
            if len(fields) < 2 or ':' not in fields[1]:
                continue
            offset = int(fields[1].rsplit(':', 1)[1], 16) - base
            if 0 <= offset < _PG * _SLOTS and offset % _PG == 0:
                slots.add(offset // _PG)
    return frozenset(slots)


def host_participant_slots(domain_id: int) -> Optional[FrozenSet[int]]:
    """discovery_slots of this host (None where /proc/net/udp cannot be read)."""
    texts = []
    for path in ('/proc/net/udp', '/proc/net/udp6'):
        try:
            with open(path) as f:
                texts.append(f.read())
        except OSError:
            pass
    return discovery_slots(texts, domain_id) if texts else None


def integrated_participants(node) -> int:
    """Participants of the graph whose every topic endpoint has a known node.

    The first 12 bytes of an endpoint's gid are its participant's GUID prefix; an endpoint
    whose participant's node names have not arrived yet is owned by "_NODE_NAME_UNKNOWN_".
    """
    known: Dict[bytes, bool] = {}
    for topic, _ in node.get_topic_names_and_types():
        for info in (node.get_publishers_info_by_topic(topic)
                     + node.get_subscriptions_info_by_topic(topic)):
            prefix = bytes(info.endpoint_gid[:12])
            named = info.node_name != '_NODE_NAME_UNKNOWN_'
            known[prefix] = known.get(prefix, True) and named
    return sum(known.values())


class GraphWatch:
    """When the visible graph last changed, and whether a named node is there or absent by now.

    Pure (no rclpy): ``update`` gets the node names seen at ``now_s`` (monotonic seconds)
    and, where known, the participant slots bound on this host (host_participant_slots) and
    the number of participants integrated in the graph (integrated_participants). A node not
    in the graph is "absent"
    - at once (names quiet for CENSUS_QUIET_S) when every participant of the host is in the
      graph with its node names: nothing can still be arriving. Not while a participant that
      left may still be counted (its slot freed but the count not down yet: a killed process's
      endpoints stay until its lease ends; at most STALE_S);
    - otherwise, while a participant that appeared in the last NEW_PARTICIPANT_S has not
      changed the graph yet, wait for it (those bound at the first update count as just
      appeared); then once other nodes (not hidden `_` ones) are visible and the names stayed
      the same for NODE_SEARCH_S; an empty graph after ``empty_after_s`` unchanged.
    """

    def __init__(self, now_s: float, empty_after_s: float = math.inf) -> None:
        self.names: Tuple[str, ...] = ()
        self.changed_at_s = now_s
        self.empty_after_s = empty_after_s
        self.slots: Optional[FrozenSet[int]] = None
        self.slot_added_at_s = self.slot_removed_at_s = -math.inf
        self.integrated = 0
        self.departures = 0     # participants that left whose count has not gone down yet

    def update(self, names, now_s: float, slots: Optional[FrozenSet[int]] = None,
               integrated: int = 0) -> None:
        names = tuple(sorted(names))
        if names != self.names:          # still discovering: the quiet window starts again
            self.names, self.changed_at_s = names, now_s
        if slots is not None and self.slots is None:
            self.slot_added_at_s = now_s  # what was bound at the start may still be arriving
        elif slots is not None and self.slots is not None:
            if slots - self.slots:
                self.slot_added_at_s = now_s
            if self.slots - slots:
                self.slot_removed_at_s = now_s
                self.departures += len(self.slots - slots)
        if integrated < self.integrated:
            self.departures = max(0, self.departures - (self.integrated - integrated))
        if now_s - self.slot_removed_at_s >= STALE_S:
            self.departures = 0
        self.slots, self.integrated = slots, integrated

    def quiet_for_s(self, now_s: float) -> float:
        return now_s - self.changed_at_s

    def census_complete(self) -> bool:
        """Every participant bound on this host is in the graph with its node names (and
        none that left may be counted in place of a newcomer)."""
        return (self.slots is not None and self.integrated >= len(self.slots)
                and self.departures == 0)

    def settled(self, now_s: float) -> bool:
        """True once a node not in the graph would be called absent: the list is complete
        (for ``node list``; '/' is no node's name)."""
        return self.verdict('/', now_s) is False

    def verdict(self, wanted: str, now_s: float) -> Optional[bool]:
        """True: ``wanted`` ('/ns/name') is there; False: it is absent; None: wait and see."""
        if wanted in self.names:
            return True
        quiet_s = self.quiet_for_s(now_s)
        if self.census_complete():
            return False if quiet_s >= CENSUS_QUIET_S else None
        newcomer_unseen = self.changed_at_s <= self.slot_added_at_s
        if newcomer_unseen and now_s - self.slot_added_at_s < NEW_PARTICIPANT_S:
            return None
        visible = any(not n.rsplit('/', 1)[-1].startswith('_') for n in self.names)
        if (visible and quiet_s >= NODE_SEARCH_S) or quiet_s >= self.empty_after_s:
            return False
        return None


def all_node_names(node) -> List[str]:
    """'/ns/name' of every node of the graph, hidden ones included."""
    return sorted({('/' if ns == '/' else ns + '/') + name
                   for name, ns in node.get_node_names_and_namespaces()})


def observe(watch: GraphWatch, node, now_s: float) -> None:
    """Update ``watch`` from ``node``'s view of the graph and this host's participants."""
    import os

    domain = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    slots = host_participant_slots(domain)
    watch.update(all_node_names(node), now_s, slots,
                 integrated_participants(node) if slots is not None else 0)


def absolute_name(node_name: str) -> str:
    return node_name if node_name.startswith('/') else '/' + node_name


def wait_for_node(node, node_name: str, timeout_s: float) -> bool:
    """True as soon as ``node_name`` ('/name' or 'name') is in the graph, else False.

    A new participant needs a moment to discover the graph (at once on this loopback-only
    set-up, or after 1.5-2 s on a loaded machine): "not there" follows GraphWatch's rule,
    an empty graph is waited on up to ``timeout_s``.
    """
    import rclpy

    wanted = absolute_name(node_name)
    start = time.monotonic()
    watch = GraphWatch(start, empty_after_s=timeout_s)
    while True:
        now = time.monotonic()
        observe(watch, node, now)
        verdict = watch.verdict(wanted, now)
        if verdict is not None:
            return verdict
        if now - start >= timeout_s:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)


def _discover(session: _Session, seconds: float) -> None:
    """Spin until the graph has been seen for ``seconds``, stopping early once it is stable."""
    end = time.monotonic() + seconds
    last, stable_since = None, time.monotonic()
    while time.monotonic() < end:
        session.spin(0.05)
        now = (tuple(full_node_names(session.node)),
               tuple(n for n, _ in session.node.get_topic_names_and_types()))
        if now != last:
            last, stable_since = now, time.monotonic()
        elif now[0] and time.monotonic() - stable_since > 0.6:
            return


def graph_names(args) -> Tuple[List[str], List[Tuple[str, List[str]]]]:
    """(node names, [(topic, types)]) of the graph: from the daemon, else discovered here."""
    from ros2_standin import daemon as ros2_daemon

    if not args.no_daemon:
        answer = ros2_daemon.ask({'op': 'graph', 'spin_time': args.spin_time},
                                 args.spin_time + 30.0)
        if answer is not None and 'nodes' in answer:
            return answer['nodes'], [(n, t) for n, t in answer['topics']]
    session = _Session()
    try:
        _discover(session, args.spin_time)
        return (full_node_names(session.node),
                sorted(session.node.get_topic_names_and_types()))
    finally:
        session.close()


def cmd_node_list(args) -> int:
    for name in graph_names(args)[0]:
        print(name)
    return 0


def cmd_topic_list(args) -> int:
    for name, types in graph_names(args)[1]:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type' (ImportError / AttributeError if not installed)."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def message_to_dict(msg) -> Dict[str, Any]:
    """A message as an ordered dict of plain values (as rosidl_runtime_py does for YAML)."""
    out: Dict[str, Any] = {}
    for field in msg.get_fields_and_field_types():
        out[field] = _plain(getattr(msg, field))
    return out


def _plain(value):
    if hasattr(value, 'get_fields_and_field_types'):
        return message_to_dict(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, 'tolist'):            # numpy arrays and array.array
        return value.tolist()
    if isinstance(value, bytes):
        return list(value)
    return value


def message_to_yaml(msg) -> str:
    """Block YAML of a message, fields in declaration order (ros2 topic echo's format)."""
    return yaml.dump(message_to_dict(msg), default_flow_style=False, sort_keys=False,
                     allow_unicode=True, width=math.inf)


def _topic_type(session: _Session, topic: str, timeout_s: float) -> Optional[str]:
    end = time.monotonic() + timeout_s
    while True:
        types = dict(session.node.get_topic_names_and_types())
        if topic in types and types[topic]:
            return types[topic][0]
        if time.monotonic() >= end:
            return None
        session.spin(0.05)


def _echo_qos(session: _Session, topic: str):
    """A QoS that matches every publisher of ``topic`` and gets latched messages too."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    infos = session.node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                                   for i in infos)
    latched = bool(infos) and all(
        i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        depth=10,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _subscribe(session: _Session, topic: str, timeout_s: float, callback):
    type_name = _topic_type(session, topic, timeout_s)
    if type_name is None:
        raise RuntimeError(f'WARNING: topic [{topic}] does not appear to be published yet\n'
                           f'Could not determine the type for the passed topic')
    try:
        cls = message_class(type_name)
    except (ImportError, AttributeError, ValueError):
        raise RuntimeError(f"The message type '{type_name}' is invalid") from None
    return session.node.create_subscription(cls, topic, callback, _echo_qos(session, topic))


def _shutdown_exception():
    from rclpy.executors import ExternalShutdownException

    return ExternalShutdownException


def cmd_topic_echo(args) -> int:
    session = _Session()
    got: List[Any] = []
    try:
        _subscribe(session, args.topic_name, args.spin_time + 4.0, got.append)
        while True:
            session.rclpy.spin_once(session.node, timeout_sec=0.1)
            while got:
                print(message_to_yaml(got.pop(0)) + '---', flush=True)
                if args.once:
                    return 0
    except (KeyboardInterrupt, _shutdown_exception()):
        return 0
    finally:
        session.close()


def rate_figures(arrivals_s: List[float]) -> Optional[Tuple[float, float, float, float, int]]:
    """(average rate [Hz], min, max, std dev of the periods [s], window) of arrival times."""
    if len(arrivals_s) < 2:
        return None
    periods = [b - a for a, b in zip(arrivals_s, arrivals_s[1:])]
    mean = sum(periods) / len(periods)
    std = math.sqrt(sum((p - mean) ** 2 for p in periods) / len(periods))
    rate = 1.0 / mean if mean > 0 else math.inf
    return rate, min(periods), max(periods), std, len(periods)


def cmd_topic_hz(args) -> int:
    session = _Session()
    arrivals: List[float] = []

    def on_msg(_msg) -> None:
        arrivals.append(time.monotonic())
        del arrivals[:-(args.window + 1)]

    try:
        _subscribe(session, args.topic_name, args.spin_time + 4.0, on_msg)
        next_print = time.monotonic() + 1.0
        while True:
            session.rclpy.spin_once(session.node, timeout_sec=0.05)
            if time.monotonic() < next_print:
                continue
            next_print += 1.0
            figures = rate_figures(arrivals)
            if figures is None:
                continue
            rate, lo, hi, std, n = figures
            print(f'average rate: {rate:.3f}\n\tmin: {lo:.3f}s max: {hi:.3f}s '
                  f'std dev: {std:.5f}s window: {n + 1}', flush=True)
    except (KeyboardInterrupt, _shutdown_exception()):
        return 0
    finally:
        session.close()


def call_parameter_service(node_name: str, srv_name: str, request, timeout_s: float,
                           no_daemon: bool = False):
    """Call NODE's rcl_interfaces service ``srv_name`` ('GetParameters', ...); its response.

    Through the daemon (ros2_standin/daemon.py) where one runs or can be started, else from a
    participant of this process. RuntimeError('Node not found') if the node is not there.
    """
    from ros2_standin import daemon as ros2_daemon

    node_name = absolute_name(node_name)
    suffix = ''.join('_' + ch.lower() if ch.isupper() else ch for ch in srv_name)[1:]
    srv_type = f'rcl_interfaces/srv/{srv_name}'
    if not no_daemon:
        response = ros2_daemon.call_service(node_name, f'{node_name}/{suffix}', srv_type,
                                            request, timeout_s)
        if response is False:
            raise RuntimeError('Node not found')
        if response is not None:
            return response
    session = _Session()
    try:
        if not wait_for_node(session.node, node_name, timeout_s):
            raise RuntimeError('Node not found')
        client = session.node.create_client(message_class(srv_type), f'{node_name}/{suffix}')
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise RuntimeError('Node not found')
        future = client.call_async(request)
        session.rclpy.spin_until_future_complete(session.node, future, timeout_sec=timeout_s)
        if not future.done() or future.result() is None:
            raise RuntimeError(f"Exception while calling service of node '{node_name}'")
        return future.result()
    finally:
        session.close()


def list_parameters(node_name: str, args) -> List[str]:
    from rcl_interfaces.srv import ListParameters

    res = call_parameter_service(node_name, 'ListParameters', ListParameters.Request(),
                                 args.timeout, args.no_daemon)
    return sorted(res.result.names)


def cmd_param_list(args) -> int:
    if args.node_name:
        for p in list_parameters(args.node_name, args):
            print(f'  {p}')
        return 0
    for name in graph_names(args)[0]:
        print(f'{name}:')
        for p in list_parameters(name, args):
            print(f'  {p}')
    return 0


def add_parsers(sub, param_sub) -> None:
    """Add `node`, `topic` and `param list` to the front-end's argparse sub-parsers."""
    node = sub.add_parser('node', help='Various node related sub-commands')
    nsub = node.add_subparsers(dest='node_verb', required=True)
    nlist = nsub.add_parser('list', help='Output a list of available nodes')
    topic = sub.add_parser('topic', help='Various topic related sub-commands')
    tsub = topic.add_subparsers(dest='topic_verb', required=True)
    tlist = tsub.add_parser('list', help='Output a list of available topics')
    tlist.add_argument('-t', '--show-types', action='store_true',
                       help='Additionally show the topic type')
    echo = tsub.add_parser('echo', help='Output messages from a topic')
    echo.add_argument('topic_name')
    echo.add_argument('--once', action='store_true', help='Print the first message and exit')
    hz = tsub.add_parser('hz', help='Print the average publishing rate to screen')
    hz.add_argument('topic_name')
    hz.add_argument('-w', '--window', type=int, default=10000,
                    help='window size, in # of messages, for calculating rate')
    plist = param_sub.add_parser('list', help='Output a list of available parameters')
    plist.add_argument('node_name', nargs='?')
    plist.add_argument('--timeout', type=float, default=5.0)
    for p in (nlist, tlist, echo, hz, plist):
        p.add_argument('--spin-time', type=float, default=DEFAULT_SPIN_S,
                       help='Longest wait for the graph to settle')
    for p in (nlist, tlist, plist):
        add_no_daemon(p)


def add_no_daemon(parser) -> None:
    parser.add_argument('--no-daemon', action='store_true',
                        help='Do not spawn nor use an already running daemon')


def dispatch(args) -> Optional[int]:
    """Run an introspection verb; None if ``args`` names none of them."""
    if args.verb == 'node':
        return cmd_node_list(args)
    if args.verb == 'topic':
        return {'list': cmd_topic_list, 'echo': cmd_topic_echo,
                'hz': cmd_topic_hz}[args.topic_verb](args)
    if args.verb == 'param' and args.param_verb == 'list':
        return cmd_param_list(args)
    if args.verb == 'daemon':
        from ros2_standin import daemon as ros2_daemon
        return ros2_daemon.cmd_daemon(args)
    return None


if __name__ == '__main__':
    sys.exit("use the 'ros2' command")
