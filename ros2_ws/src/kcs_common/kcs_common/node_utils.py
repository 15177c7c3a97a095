"""Small helpers every node of the project shares: QoS profiles, parameters, the Jazzy main.

- QoS: the path is latched (TRANSIENT_LOCAL, RELIABLE, depth 1); state, commands and guidance
  are RELIABLE with a deep history (a recording must lose nothing); /clock as rclpy expects.
- `declare_parameters(node, specs)`: declare with a ParameterDescriptor (description, range,
  read-only) and validate the start-up values; a bad value raises `StartupError` naming the
  parameter.
- `run_node(factory)`: the Jazzy node main: `rclpy.init()`, spin in try, catch
  KeyboardInterrupt / ExternalShutdownException, close and destroy the node,
  `rclpy.try_shutdown()`; a `StartupError` ends the process with its message and exit code 2.
  Ctrl-C ends a node as SIGTERM does: the signal is remembered, the spin returns within 0.25 s
  and the node closes with its context still up (no KeyboardInterrupt in the middle of rclpy,
  no context shut down under a callback); exit 0, no traceback.
"""
from __future__ import annotations

import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, Optional, Sequence

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rclpy.exceptions import InvalidTopicNameException
from rclpy.validate_topic_name import validate_topic_name

from kcs_common import interrupt
from kcs_common.config_io import quote

QOS_LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
# Deep enough that a passive reader (recorder, test, monitor) may lag a lockstep run, which
# runs at hundreds of steps per second, by seconds without losing a message.
QOS_STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)

# Streams that also keep their history for late joiners: the ship state and the controllers'
# status (/kcs/state, /kcs/guidance, /kcs/agent/status). A recorder or monitor whose side of
# the DDS match completed a moment after the run started still gets state 0 and learns that a
# short run finished. Compatible with VOLATILE subscribers, which simply get no history.
QOS_HISTORY = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST)




def qos_like(profile: QoSProfile, **changes) -> QoSProfile:
    """A copy of ``profile`` with some policies changed (``depth=10``, ``reliability=...``):
    the QoS of a passive reader (recorder, replay) derived from the graph's, not rebuilt."""
    out = QoSProfile(history=profile.history, depth=profile.depth,
                     reliability=profile.reliability, durability=profile.durability)
    for name, value in changes.items():
        setattr(out, name, value)
    return out


class StartupError(RuntimeError):
    """A node cannot start (an invalid parameter, a bad file); the message says why."""


@dataclass
class ParamSpec:
    """A parameter: name, default, description, and optional checks."""

    name: str
    default: Any
    description: str
    min: Optional[float] = None
    max: Optional[float] = None
    choices: Optional[Sequence[Any]] = None
    read_only: bool = False
    check: Optional[Callable[[Any], Optional[str]]] = None   # returns an error text or None


def check_value(spec: ParamSpec, value: Any) -> Optional[str]:
    """Why ``value`` is not valid for ``spec`` (None if it is)."""
    if isinstance(spec.default, bool):
        if not isinstance(value, bool):
            return f'must be a bool, got {quote(value)}'
    elif isinstance(spec.default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'must be a number, got {quote(value)}'
        if not math.isfinite(value):
            return f'must be finite, got {quote(value)}'
        if spec.min is not None and value < spec.min:
            return f'must be >= {spec.min}, got {quote(value)}'
        if spec.max is not None and value > spec.max:
            return f'must be <= {spec.max}, got {quote(value)}'
    elif isinstance(spec.default, str) and not isinstance(value, str):
        return f'must be a string, got {quote(value)}'
    if spec.choices is not None and value not in spec.choices:
        return f'must be one of {list(spec.choices)}, got {quote(value)}'
    if spec.check is not None:
        return spec.check(value)
    return None


READ_ONLY_NOTE = ' (read-only: fixed at start)'


def description_of(spec: ParamSpec) -> str:
    """The description `ros2 param describe` shows: a read-only parameter says so (with its
    own reason when the spec's text gives one, else "fixed at start")."""
    if spec.read_only and 'read-only' not in spec.description:
        return spec.description + READ_ONLY_NOTE
    return spec.description


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=description_of(spec), read_only=spec.read_only)
    if spec.choices is not None:
        desc.additional_constraints = f'one of {list(spec.choices)}'
    if isinstance(spec.default, float) and spec.min is not None and spec.max is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.min),
                                                        to_value=float(spec.max), step=0.0)]
    elif (isinstance(spec.default, int) and not isinstance(spec.default, bool)
          and spec.min is not None and spec.max is not None):
        desc.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max),
                                           step=1)]
    return desc


def declare_parameters(node: Node, specs: Iterable[ParamSpec]) -> Dict[str, Any]:
    """Declare ``specs`` on ``node``, validate the start-up values, return {name: value}.

    Ranges are checked here first (rclpy's descriptor check would refuse an out-of-range
    override with an exception that does not name our problem clearly); once a value is valid
    the full descriptor (range, read-only) is set, so `ros2 param describe` shows the range.
    An override that names no parameter of the node (a misspelt name) is warned about.
    Raises StartupError.
    """
    values: Dict[str, Any] = {}
    specs = list(specs)
    node._kcs_param_specs = {s.name: s for s in specs}   # for runtime validation
    node.add_pre_set_parameters_callback(lambda params: _integers_as_doubles(node, params))
    for spec in specs:
        values[spec.name] = _declare_one(node, spec)
    for name in unknown_overrides(node):
        node.get_logger().warning(
            f"unknown parameter override '{name}' ignored: this node has no such parameter "
            f"(its parameters: {', '.join(sorted(s.name for s in specs))})")
    return values


def _declare_one(node: Node, spec: ParamSpec) -> Any:
    """Declare one parameter (no range, writable), validate it, then set its full descriptor."""
    desc = _descriptor(spec)
    plain = ParameterDescriptor(description=description_of(spec))
    # A double accepts an integer (`-p speed_up:=20`), as users type it: rclpy would refuse
    # the override ("expecting type 'DOUBLE'"); check_value still refuses a non-number.
    plain.dynamic_typing = desc.dynamic_typing = isinstance(spec.default, float)
    try:
        param = node.declare_parameter(spec.name, spec.default, plain)
    except Exception as exc:  # type mismatch of an override, for example
        raise StartupError(f"invalid parameter '{spec.name}': {quote(str(exc))}") from None
    value = param.value
    if isinstance(spec.default, float) and isinstance(value, int) \
            and not isinstance(value, bool):
        value = float(value)   # stored as the double it is
        node.set_parameters([Parameter(spec.name, Parameter.Type.DOUBLE, value)])
    problem = check_value(spec, value)
    if problem:
        raise StartupError(f"invalid parameter '{spec.name}': {problem}")
    desc.type = node.describe_parameter(spec.name).type
    node.set_descriptor(spec.name, desc)   # range and read-only from now on
    return value


def unknown_overrides(node: Node) -> list:
    """Names of parameter overrides (``-p name:=v``, YAML) that the node has not declared.

    rclpy keeps the overrides in ``Node._parameter_overrides`` (no public accessor in Jazzy).
    """
    overrides = getattr(node, '_parameter_overrides', {}) or {}
    return sorted(n for n in overrides if n != 'use_sim_time' and not node.has_parameter(n))


def topic_name_problem(name: str) -> Optional[str]:
    """Why ``name`` is not a valid ROS topic name (None if it is), quoted bounded."""
    try:
        validate_topic_name(name)
    except InvalidTopicNameException as exc:
        return f'not a valid topic name {quote(name)}: {quote(str(exc).splitlines()[0], 160)}'
    return None


def enable_runtime_changes(node: Node, values: Dict[str, Any],
                           apply: Optional[Callable[[Dict[str, Any]], None]] = None,
                           check: Optional[Callable[[Dict[str, Any]], Optional[str]]] = None
                           ) -> None:
    """`ros2 param set` on the node's writable parameters: validated, then applied.

    on-set: ``validate_runtime_change``, then ``check(candidate values)`` (None = fine, else
    the reason it is refused); post-set: ``values`` updated in place, then ``apply(values)``.
    """
    def on_set(params) -> SetParametersResult:
        result = validate_runtime_change(node, params)
        if result.successful and check is not None:
            problem = check({**values, **{p.name: _as_spec_type(node, p) for p in params}})
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return result

    def post_set(params) -> None:
        for p in params:
            values[p.name] = _as_spec_type(node, p)
        if apply is not None:
            apply(values)

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)


def _as_spec_type(node: Node, param) -> Any:
    spec = getattr(node, '_kcs_param_specs', {}).get(param.name)
    value = param.value
    if spec is not None and isinstance(spec.default, float) and isinstance(value, int) \
            and not isinstance(value, bool):
        value = float(value)
    return value


def _integers_as_doubles(node: Node, params: list) -> list:
    """pre-set callback: an integer given for a double parameter becomes that double."""
    specs = getattr(node, '_kcs_param_specs', {})
    out = []
    for p in params:
        spec = specs.get(p.name)
        if spec is not None and isinstance(spec.default, float) \
                and p.type_ == Parameter.Type.INTEGER:
            p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
        out.append(p)
    return out


def validate_runtime_change(node: Node, params) -> SetParametersResult:
    """on-set-parameters callback body: refuse invalid values with a reason, change nothing."""
    specs = getattr(node, '_kcs_param_specs', {})
    for p in params:
        spec = specs.get(p.name)
        if spec is None:
            continue
        value = p.value
        if isinstance(spec.default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            value = float(value)
        problem = check_value(spec, value)
        if problem:
            return SetParametersResult(successful=False,
                                       reason=f"invalid parameter '{p.name}': {problem}")
    return SetParametersResult(successful=True)


class ThrottledWarnings:
    """Warn at most once per key and period, so that a stream of bad input cannot flood the log.

    ``warn(key, text, period_s)``; ``period_s = 0`` always logs.
    """

    def __init__(self, logger, period_s: float = 2.0) -> None:
        self._logger = logger
        self._period_s = period_s
        self._last: Dict[str, float] = {}

    def __call__(self, key: str, text: str, period_s: Optional[float] = None) -> None:
        now = time.monotonic()
        period = self._period_s if period_s is None else period_s
        if now - self._last.get(key, -math.inf) >= period:
            self._last[key] = now
            self._logger.warning(text)


def run_node(factory: Callable[[], Node], args: Optional[list] = None,
             executor_factory: Optional[Callable[[], Any]] = None,
             main_loop: Optional[Callable[[Node, Any], None]] = None) -> int:
    """The node main of the project (Jazzy form); returns the process exit code.

    ``executor_factory``: the executor to spin (default a SingleThreadedExecutor), in waits of
    at most SPIN_WAKE_S (:func:`_spin`). ``main_loop(node, executor)``: instead of spinning,
    run the node's own loop with an executor it may ``spin_once`` while
    :func:`node_running` (the replay node's playback); the node ends when it returns.
    """
    # Ctrl-C (SIGINT) and SIGTERM only ask the node to stop (kcs_common.interrupt.note_stop):
    # the spin sees it within SPIN_WAKE_S, returns, and the node closes (the simulator waits
    # for its last states to be acknowledged, the recorder takes what is queued) with its
    # context still up; then rclpy is shut down. rclpy's own handlers are not installed: they
    # shut the context down at once under running code, and a state in flight was lost (the
    # bag one state short, about 1 in 250 Ctrl-Cs of `tools/ctrl_c_soak.py --with-recorder`),
    # or a callback's log line failed ('Failed to publish log message to rosout'). Python's
    # KeyboardInterrupt is not raised either: it could land inside rclpy (a Task half made).
    # Signal handlers can only be set in the main thread; elsewhere rclpy's are used.
    main_thread = threading.current_thread() is threading.main_thread()
    previous = {}
    if main_thread:
        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, _on_stop_signal)
    try:
        return _run_node(factory, args, executor_factory, main_loop, own_signals=main_thread)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _on_stop_signal(signum, frame) -> None:
    """A SIGINT or SIGTERM while the node starts or runs: remember it; the spin ends."""
    interrupt.note_stop(signum)


def node_running(context) -> bool:
    """Whether a node's own loop (``run_node``'s main_loop) should go on: its context is up
    and no SIGINT or SIGTERM asked it to stop."""
    return context.ok() and not interrupt.stop_requested()


#: the longest an idle node waits before it looks whether it was asked to stop [s]
SPIN_WAKE_S = 0.25


def _spin(executor) -> None:
    """``executor.spin()``, in waits of at most SPIN_WAKE_S, until a signal asked the node to
    stop (seen between two waits: Python runs a signal's handler only then) or its context was
    shut down (at_path_end=stop). The bound also guards against a lost wake-up: with rclpy's
    handlers, in 3 of 38 runs of tests/graph/test_foundation.py an idle wind node sat in
    rcl_wait 10 s after its SIGINT, until the SIGTERM, with its context already shut down."""
    while node_running(executor.context):
        executor.spin_once(timeout_sec=SPIN_WAKE_S)


def _run_node(factory, args, executor_factory, main_loop, own_signals: bool) -> int:
    try:
        # Without rclpy's signal handlers where run_node has its own (the main thread).
        rclpy.init(args=args, signal_handler_options=(
            SignalHandlerOptions.NO if own_signals else None))
    except RCLError as exc:
        # rcl parses the --ros-args (a `-p name:=value` that is not YAML: ',pd'): say which,
        # without a traceback, and exit as for an invalid parameter.
        print(f'[ERROR] invalid command-line arguments: {exc}', file=sys.stderr)
        return 2
    if interrupt.stop_requested():
        # A Ctrl-C during the start (while the modules loaded, or before rclpy was up), that
        # Python may have dropped, or a SIGTERM: end now, as one does later.
        print(f'[INFO] interrupted ({interrupt.stop_signal_name()}) while starting: '
              'not started', file=sys.stderr)
        rclpy.try_shutdown()
        return 0
    node = None
    code = 0
    try:
        node = factory()
        executor = executor_factory() if executor_factory is not None \
            else SingleThreadedExecutor()
        executor.add_node(node)
        if main_loop is not None:
            main_loop(node, executor)
        else:
            _spin(executor)
    except StartupError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # A context shut down while the executor builds its wait set (RCLError) or takes a
        # message (a RuntimeError of pybind11, 'Unable to convert call argument'), by rclpy's
        # signal handlers (run_node off the main thread; with them in every node, 5 of 40
        # Ctrl-Cs of `tools/ctrl_c_soak.py` did this) or by the node itself: a shutdown
        # too, not a failure.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            closer = getattr(node, 'close', None)
            if callable(closer):
                closer()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
