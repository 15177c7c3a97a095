"""Small helpers every node of the project shares: QoS profiles, parameters, the Jazzy main.

- QoS: the path is latched (TRANSIENT_LOCAL, RELIABLE, depth 1); state, commands and guidance
  are RELIABLE with a deep history (a recording must lose nothing); /clock as rclpy expects.
- `declare_parameters(node, specs)`: declare with a ParameterDescriptor (description, range,
  read-only) and validate the start-up values; a bad value raises `StartupError` naming the
  parameter.
- `run_node(factory)`: the Jazzy node main: `rclpy.init()`, spin in try, catch
  KeyboardInterrupt / ExternalShutdownException, destroy the node, `rclpy.try_shutdown()`; a
  `StartupError` ends the process with its message and exit code 2.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, Optional, Sequence

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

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
            return f'must be a bool, got {value!r}'
    elif isinstance(spec.default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'must be a number, got {value!r}'
        if not math.isfinite(value):
            return f'must be finite, got {value!r}'
        if spec.min is not None and value < spec.min:
            return f'must be >= {spec.min}, got {value!r}'
        if spec.max is not None and value > spec.max:
            return f'must be <= {spec.max}, got {value!r}'
    elif isinstance(spec.default, str) and not isinstance(value, str):
        return f'must be a string, got {value!r}'
    if spec.choices is not None and value not in spec.choices:
        return f'must be one of {list(spec.choices)}, got {value!r}'
    if spec.check is not None:
        return spec.check(value)
    return None


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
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

    Ranges are checked here (not by rclpy's descriptor check) so that a bad value gives our
    message naming the parameter. Raises StartupError.
    """
    values: Dict[str, Any] = {}
    specs = list(specs)
    node._kcs_param_specs = {s.name: s for s in specs}   # for runtime validation
    node.add_pre_set_parameters_callback(lambda params: _integers_as_doubles(node, params))
    for spec in specs:
        desc = _descriptor(spec)
        # The numeric range is validated by check_value; rclpy would refuse an out-of-range
        # override with an exception that does not name our problem clearly.
        desc.floating_point_range = []
        desc.integer_range = []
        # A double accepts an integer (`-p speed_up:=20`), as users type it: rclpy would refuse
        # the override ("expecting type 'DOUBLE'"); check_value still refuses a non-number.
        desc.dynamic_typing = isinstance(spec.default, float)
        try:
            param = node.declare_parameter(spec.name, spec.default, desc)
        except Exception as exc:  # type mismatch of an override, for example
            raise StartupError(f"invalid parameter '{spec.name}': {exc}") from None
        value = param.value
        if isinstance(spec.default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            value = float(value)
            if not spec.read_only:   # store it as the double it is (read-only: cannot re-set)
                node.set_parameters([Parameter(spec.name, Parameter.Type.DOUBLE, value)])
        problem = check_value(spec, value)
        if problem:
            raise StartupError(f"invalid parameter '{spec.name}': {problem}")
        values[spec.name] = value
    return values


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
             executor_factory: Optional[Callable[[], Any]] = None) -> int:
    """The node main of the project (Jazzy form); returns the process exit code."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        if executor_factory is None:
            rclpy.spin(node)
        else:
            executor = executor_factory()
            executor.add_node(node)
            executor.spin()
    except StartupError as exc:
        print(f'[ERROR] {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # A SIGTERM can shut the context down while the executor builds its wait set: that is
        # a shutdown too, not a failure.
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
