"""A small `ros2` front-end for machines where ROS 2 comes from wheels and ros2cli is missing.

It behaves like the real command for the verbs this project's README uses:

    ros2 run PKG EXE [args...]             ament index lookup, exec of <prefix>/lib/PKG/EXE
    ros2 param get NODE NAME                through rcl_interfaces/srv/GetParameters
    ros2 param set NODE NAME VALUE          through rcl_interfaces/srv/SetParameters
    ros2 param list [NODE]                  through rcl_interfaces/srv/ListParameters
    ros2 node list, ros2 topic list [-t], ros2 topic echo TOPIC [--once], ros2 topic hz TOPIC
                                            (ros2_standin/introspect.py)

    ros2 daemon start|stop|status           the graph daemon (ros2_standin/daemon.py)

`param`, `node list` and `topic list` ask a daemon that stays in the graph (started in the
background on first use, one per user and ROS_DOMAIN_ID, exits after 15 min idle), so an
unknown node is answered "Node not found" from an already-discovered graph at once, once
every DDS participant of the host is accounted for (ros2_introspect.GraphWatch); a fresh
process (`--no-daemon`, or KCS_ROS2_NO_DAEMON=1) must discover the graph first.

Error words and exit codes follow ros2cli (Jazzy): "Package 'x' not found" and
"No executable found" with exit code 1; `run` passes the executable's exit code through
(the process is replaced by the executable, so signals reach it directly). Any other verb
says that it needs a full ROS 2 install. Where the real `ros2` exists, env.sh does not put
this one on PATH.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Optional, Sequence

from ros2_standin import daemon as ros2_daemon
from ros2_standin import introspect as ros2_introspect

FULL_INSTALL_HINT = (
    "ros2 {verb}: not available in this environment (ROS 2 from PyPI wheels has no ros2cli).\n"
    "This front-end supports 'ros2 run', 'ros2 param get|set|list', 'ros2 node list',\n"
    "'ros2 topic list|echo|hz' and 'ros2 daemon start|stop|status'; for the rest use a full\n"
    "ROS 2 Jazzy install (Ubuntu 24.04, ROS apt repository), where the real ros2 is used."
)


def find_executable(package: str, executable: str) -> str:
    """Return the path of EXE in PKG's lib folder, or raise RuntimeError with ros2cli's words."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except (PackageNotFoundError, ValueError):
        raise RuntimeError(f"Package '{package}' not found") from None
    base = os.path.join(prefix, 'lib', package)
    matches = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        for name in sorted(filenames):
            path = os.path.join(dirpath, name)
            if name == executable and os.access(path, os.X_OK):
                matches.append(path)
    if not matches:
        raise RuntimeError('No executable found')
    if len(matches) > 1:
        raise RuntimeError('Multiple executables found:' + ''.join(f'\n- {p}' for p in matches))
    return matches[0]


def cmd_run(args: argparse.Namespace) -> int:
    path = find_executable(args.package_name, args.executable_name)
    argv = [path] + list(args.argv)
    if args.prefix:
        import shlex
        argv = shlex.split(args.prefix) + argv
    sys.stdout.flush()
    sys.stderr.flush()
    os.execvp(argv[0], argv)
    return 1  # not reached


def parse_parameter_value(text: str) -> Any:
    """Turn a command-line value into a Python value the way ros2param does (YAML rules)."""
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return text if value is None else value


def to_parameter_value(value: Any):
    from rcl_interfaces.msg import ParameterType, ParameterValue

    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, value
    elif isinstance(value, list) and value and all(isinstance(v, bool) for v in value):
        pv.type, pv.bool_array_value = ParameterType.PARAMETER_BOOL_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, int) for v in value):
        pv.type, pv.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, value
    elif isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
        pv.type = ParameterType.PARAMETER_DOUBLE_ARRAY
        pv.double_array_value = [float(v) for v in value]
    elif isinstance(value, list) and all(isinstance(v, str) for v in value):
        pv.type, pv.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, value
    else:
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, str(value)
    return pv


def describe_parameter_value(pv) -> str:
    """Format a ParameterValue as `ros2 param get` prints it."""
    from rcl_interfaces.msg import ParameterType as T

    table = {
        T.PARAMETER_BOOL: ('Boolean value is:', pv.bool_value),
        T.PARAMETER_INTEGER: ('Integer value is:', pv.integer_value),
        T.PARAMETER_DOUBLE: ('Double value is:', pv.double_value),
        T.PARAMETER_STRING: ('String value is:', pv.string_value),
        T.PARAMETER_BYTE_ARRAY: ('Byte values are:', list(pv.byte_array_value)),
        T.PARAMETER_BOOL_ARRAY: ('Boolean values are:', list(pv.bool_array_value)),
        T.PARAMETER_INTEGER_ARRAY: ('Integer values are:', list(pv.integer_array_value)),
        T.PARAMETER_DOUBLE_ARRAY: ('Double values are:', list(pv.double_array_value)),
        T.PARAMETER_STRING_ARRAY: ('String values are:', list(pv.string_array_value)),
    }
    if pv.type == T.PARAMETER_NOT_SET:
        return 'Parameter not set.'
    label, value = table.get(pv.type, ('Unknown parameter type', None))
    return f'{label} {value}'


def cmd_param(args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import GetParameters, SetParameters

    if args.param_verb == 'get':
        req = GetParameters.Request(names=[args.parameter_name])
        res = ros2_introspect.call_parameter_service(args.node_name, 'GetParameters', req,
                                                     args.timeout, args.no_daemon)
        if not res.values:
            raise RuntimeError('Parameter not set')
        print(describe_parameter_value(res.values[0]))
        return 0
    value = to_parameter_value(parse_parameter_value(args.value))
    req = SetParameters.Request(parameters=[Parameter(name=args.parameter_name, value=value)])
    res = ros2_introspect.call_parameter_service(args.node_name, 'SetParameters', req,
                                                 args.timeout, args.no_daemon)
    result = res.results[0]
    if result.successful:
        print('Set parameter successful')
        return 0
    msg = 'Setting parameter failed'
    if result.reason:
        msg += ': ' + result.reason
    print(msg, file=sys.stderr)
    return 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='ros2', description='ros2 front-end (run, param, node, topic) for ROS 2 from wheels')
    sub = parser.add_subparsers(dest='verb', metavar='Call `ros2 <command> -h` for more detail')
    run = sub.add_parser('run', help='Run a package specific executable')
    run.add_argument('--prefix', help='Prefix command, which should go before the executable')
    run.add_argument('package_name', help='Name of the ROS package')
    run.add_argument('executable_name', help='Name of the executable')
    run.add_argument('argv', nargs=argparse.REMAINDER,
                     help='Pass arbitrary arguments to the executable')
    param = sub.add_parser('param', help='Various param related sub-commands')
    psub = param.add_subparsers(dest='param_verb', required=True)
    get = psub.add_parser('get', help='Get parameter')
    get.add_argument('node_name')
    get.add_argument('parameter_name')
    setp = psub.add_parser('set', help='Set parameter')
    setp.add_argument('node_name')
    setp.add_argument('parameter_name')
    setp.add_argument('value')
    for p in (get, setp):
        p.add_argument('--timeout', type=float, default=5.0,
                       help='Seconds to wait for the node (default 5)')
        ros2_introspect.add_no_daemon(p)
    ros2_introspect.add_parsers(sub, psub)
    ros2_daemon.add_parser(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    known = {'run', 'param', 'node', 'topic', 'daemon', '-h', '--help'}
    if argv and argv[0] not in known:
        print(FULL_INSTALL_HINT.format(verb=argv[0]), file=sys.stderr)
        return 1
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return 0
    try:
        if args.verb == 'run':
            return cmd_run(args)
        code = ros2_introspect.dispatch(args)
        return cmd_param(args) if code is None else code
    except RuntimeError as exc:
        print(exc, file=sys.stderr)
        return 1
    except BrokenPipeError:
        # `ros2 topic echo ... | head`: the reader left; end as ros2cli does, without a
        # traceback (stdout is pointed at devnull so that the exit's flush cannot fail too)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == '__main__':
    sys.exit(main())
