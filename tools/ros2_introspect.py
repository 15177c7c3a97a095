"""The introspection verbs of the wheel environment's `ros2` front-end (tools/ros2_frontend.py).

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
hides them. No daemon: the graph is discovered for about a second (`--spin-time`).
"""
from __future__ import annotations

import importlib
import math
import sys
import time
from typing import Any, Dict, List, Optional, Tuple

import yaml

DEFAULT_SPIN_S = 1.0
#: Seconds to look for a named node before "Node not found".
NODE_SEARCH_S = 1.2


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


def wait_for_node(node, node_name: str, timeout_s: float) -> bool:
    """True as soon as ``node_name`` ('/name' or 'name') is in the graph, else False.

    No daemon holds the graph here, so a new participant needs a moment to discover it (on
    this loopback-only set-up at once, or after 1.5-2 s on a loaded machine). "Not there" is
    concluded NODE_SEARCH_S after other nodes became visible (the graph was seen and the node
    is not in it); while nothing is visible it waits up to ``timeout_s``.
    """
    import rclpy

    wanted = node_name if node_name.startswith('/') else '/' + node_name
    start = time.monotonic()
    seen_at = None
    while True:
        names = full_node_names(node)
        if wanted in names:
            return True
        now = time.monotonic()
        if names and seen_at is None:
            seen_at = now
        if now - start >= timeout_s or (seen_at is not None and now - seen_at >= NODE_SEARCH_S):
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
        elif now[0] and time.monotonic() - stable_since > 0.4:
            return


def cmd_node_list(args) -> int:
    session = _Session()
    try:
        _discover(session, args.spin_time)
        for name in full_node_names(session.node):
            print(name)
    finally:
        session.close()
    return 0


def cmd_topic_list(args) -> int:
    session = _Session()
    try:
        _discover(session, args.spin_time)
        for name, types in sorted(session.node.get_topic_names_and_types()):
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    finally:
        session.close()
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


def list_parameters(session: _Session, node_name: str, timeout_s: float) -> List[str]:
    from rcl_interfaces.srv import ListParameters

    client = session.node.create_client(ListParameters, f'{node_name}/list_parameters')
    if not client.wait_for_service(timeout_sec=timeout_s):
        raise RuntimeError(f"Wait for service timed out waiting for parameter services for "
                           f"node {node_name}")
    future = client.call_async(ListParameters.Request())
    session.rclpy.spin_until_future_complete(session.node, future, timeout_sec=timeout_s)
    if future.result() is None:
        raise RuntimeError(f"Exception while calling service of node '{node_name}'")
    return sorted(future.result().result.names)


def cmd_param_list(args) -> int:
    session = _Session()
    try:
        if args.node_name:
            name = args.node_name if args.node_name.startswith('/') else '/' + args.node_name
            if not wait_for_node(session.node, name, args.timeout):
                raise RuntimeError('Node not found')
            for p in list_parameters(session, name, args.timeout):
                print(f'  {p}')
            return 0
        _discover(session, args.spin_time)
        for name in full_node_names(session.node):
            print(f'{name}:')
            for p in list_parameters(session, name, args.timeout):
                print(f'  {p}')
    finally:
        session.close()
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
                       help='Seconds to discover the graph (no daemon here)')


def dispatch(args) -> Optional[int]:
    """Run an introspection verb; None if ``args`` names none of them."""
    if args.verb == 'node':
        return cmd_node_list(args)
    if args.verb == 'topic':
        return {'list': cmd_topic_list, 'echo': cmd_topic_echo,
                'hz': cmd_topic_hz}[args.topic_verb](args)
    if args.verb == 'param' and args.param_verb == 'list':
        return cmd_param_list(args)
    return None


if __name__ == '__main__':
    sys.exit('use tools/bin/ros2')
