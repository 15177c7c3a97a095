"""The graph daemon of the wheel environment's `ros2` front-end (`ros2 daemon start|stop|status`).

Why: a fresh `ros2` process must discover the graph before it can say that a node is *not*
there; it concludes so only after the visible graph stayed the same for NODE_SEARCH_S (2 s)
(concluding sooner gave false "Node not found" for running nodes). Like ros2cli's daemon, this
one stays in the graph: the first `ros2 param|node|topic list` call starts it in the
background, later calls ask it and get an answer from an already-discovered graph (an
unknown node at once, a known node's parameters through service clients it keeps).
"Not there" follows ros2_introspect.GraphWatch: at once when every DDS participant bound on
this host (its discovery port in /proc/net/udp) is in the daemon's graph with its node names;
a participant that appeared moments ago and is not in the graph yet (a node just started) is
waited for, so that a running node is not answered "Node not found".

What: one process per user, ROS_DOMAIN_ID and DDS set-up (ROS_AUTOMATIC_DISCOVERY_RANGE,
ROS_STATIC_PEERS, RMW_IMPLEMENTATION, FASTRTPS_DEFAULT_PROFILES_FILE): a hidden node
`_ros2_daemon_<pid>` and a Unix socket (no network) in a folder only this user can read,
`$XDG_RUNTIME_DIR` or the temp folder, `kcs-ros2-daemon-<uid>/d<domain>-<hash>.sock`. One
JSON line in, one out: `status`, `stop`, `graph`, `find_node`, `call` (a service request in
CDR, base64). It exits after KCS_ROS2_DAEMON_IDLE_S (default 900 s) without a request, on
`ros2 daemon stop` or SIGTERM. A front-end verb that cannot reach it (or `--no-daemon`, or
KCS_ROS2_NO_DAEMON=1) works on its own, as before. Where the real ros2cli exists, neither
this file nor the front-end is used.
"""
from __future__ import annotations

import base64
import fcntl
import hashlib
import json
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from typing import Any, Dict, Optional

from ros2_standin import introspect as ri

DEFAULT_IDLE_S = 900.0      #: the daemon exits after this long without a request
START_WAIT_S = 30.0         #: longest wait for a daemon just started (a loaded machine)
EMPTY_GRAPH_S = 5.0         #: an empty graph counts as settled after this long unchanged
_ENV_KEYS = ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY',
             'RMW_IMPLEMENTATION', 'FASTRTPS_DEFAULT_PROFILES_FILE')


def daemon_disabled() -> bool:
    return os.environ.get('KCS_ROS2_NO_DAEMON', '') not in ('', '0')


def socket_path() -> str:
    """The socket of this user's daemon for the current domain and DDS set-up."""
    base = os.environ.get('XDG_RUNTIME_DIR') or tempfile.gettempdir()
    folder = os.path.join(base, f'kcs-ros2-daemon-{os.getuid()}')
    os.makedirs(folder, mode=0o700, exist_ok=True)
    st = os.stat(folder)
    if st.st_uid != os.getuid() or st.st_mode & 0o077:
        raise RuntimeError(f'ros2 daemon: {folder} is not private to this user')
    domain = os.environ.get('ROS_DOMAIN_ID', '0') or '0'
    key = '\n'.join(f'{k}={os.environ.get(k, "")}' for k in _ENV_KEYS)
    digest = hashlib.sha1(key.encode()).hexdigest()[:10]
    return os.path.join(folder, f'd{domain}-{digest}.sock')


def _lock_is_held(sock_path: str) -> bool:
    """True while a daemon of ``sock_path`` runs (it holds the lock file all its life)."""
    try:
        fd = os.open(sock_path + '.lock', os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


# ---------------------------------------------------------------------------------- client

def request(message: Dict[str, Any], reply_timeout_s: float = 60.0,
            sock_path: Optional[str] = None) -> Optional[Dict[str, Any]]:
    """Send one request to the running daemon; its answer, or None when none answers."""
    sock_path = sock_path or socket_path()
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as conn:
            conn.settimeout(reply_timeout_s)
            conn.connect(sock_path)
            conn.sendall(json.dumps(message).encode() + b'\n')
            data = b''
            while not data.endswith(b'\n'):
                chunk = conn.recv(65536)
                if not chunk:
                    return None
                data += chunk
        return json.loads(data)
    except (OSError, ValueError):
        return None


def start(idle_s: Optional[float] = None) -> bool:
    """Start the daemon in the background unless one runs; True once it answers."""
    sock_path = socket_path()
    if request({'op': 'status'}, 10.0, sock_path) is not None:
        return True
    idle_s = idle_s if idle_s is not None else float(
        os.environ.get('KCS_ROS2_DAEMON_IDLE_S', DEFAULT_IDLE_S))
    log = open(sock_path + '.log', 'w')
    cmd = [sys.executable, '-m', 'ros2_standin.daemon', '--serve', sock_path, str(idle_s)]
    subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log, cwd='/',
                     start_new_session=True, close_fds=True)
    log.close()
    deadline = time.monotonic() + START_WAIT_S
    while time.monotonic() < deadline:
        if request({'op': 'status'}, 10.0, sock_path) is not None:
            return True
        time.sleep(0.05)
    return False


def ask(message: Dict[str, Any], reply_timeout_s: float) -> Optional[Dict[str, Any]]:
    """A request to the daemon, started first if none runs; None: do without it."""
    if daemon_disabled():
        return None
    answer = request(message, reply_timeout_s)
    if answer is None and start():
        answer = request(message, reply_timeout_s)
    return answer


def stop() -> bool:
    """Stop the daemon; False if none was running. Returns once it has gone."""
    sock_path = socket_path()
    if request({'op': 'stop'}, 10.0, sock_path) is None and not _lock_is_held(sock_path):
        return False
    deadline = time.monotonic() + 20.0
    while _lock_is_held(sock_path) and time.monotonic() < deadline:
        time.sleep(0.05)
    return True


def call_service(node_name: str, service: str, srv_type: str, req, timeout_s: float):
    """Call NODE's service through the daemon: the response, False (node not found) or None
    (no daemon)."""
    from rclpy.serialization import deserialize_message, serialize_message

    payload = base64.b64encode(serialize_message(req)).decode()
    answer = ask({'op': 'call', 'node': node_name, 'service': service, 'type': srv_type,
                  'request': payload, 'timeout': timeout_s}, 3 * timeout_s + 30.0)
    if answer is None:
        return None
    if not answer.get('found', False):
        return False
    if 'error' in answer:
        raise RuntimeError(answer['error'])
    cls = ri.message_class(srv_type)
    return deserialize_message(base64.b64decode(answer['response']), cls.Response)


def cmd_daemon(args) -> int:
    """`ros2 daemon start|stop|status` with ros2cli's words."""
    if args.daemon_verb == 'status':
        running = request({'op': 'status'}, 10.0) is not None
        print('The daemon is running' if running else 'The daemon is not running')
        return 0
    if args.daemon_verb == 'stop':
        print('The daemon has been stopped' if stop() else 'The daemon is not running')
        return 0
    if request({'op': 'status'}, 10.0) is not None:
        print('The daemon is already running')
        return 0
    if not start(args.idle_timeout):
        raise RuntimeError('The daemon did not start (see ' + socket_path() + '.log)')
    print('The daemon has been started')
    return 0


def add_parser(sub) -> None:
    daemon = sub.add_parser('daemon', help='Various daemon related sub-commands')
    dsub = daemon.add_subparsers(dest='daemon_verb', required=True)
    dstart = dsub.add_parser('start', help='Start the daemon if it isn\'t running')
    dstart.add_argument('--idle-timeout', type=float, default=None,
                        help=f'Seconds without a request before it exits '
                             f'(default KCS_ROS2_DAEMON_IDLE_S or {DEFAULT_IDLE_S:.0f})')
    dsub.add_parser('stop', help='Stop the daemon if it is running')
    dsub.add_parser('status', help='Output the status of the daemon')


# ---------------------------------------------------------------------------------- server

class _Daemon:
    """The hidden node, its GraphWatch and its service clients; one request at a time."""

    def __init__(self, idle_s: float) -> None:
        import rclpy

        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node(f'_ros2_daemon_{os.getpid()}',
                                      start_parameter_services=False)
        self.started_s = time.monotonic()
        self.watch = ri.GraphWatch(self.started_s, empty_after_s=EMPTY_GRAPH_S)
        self.clients: Dict[tuple, Any] = {}
        self.idle_s, self.last_request_s, self.running = idle_s, self.started_s, True

    def tick(self, timeout_s: float = 0.0) -> None:
        self.rclpy.spin_once(self.node, timeout_sec=timeout_s)
        ri.observe(self.watch, self.node, time.monotonic())

    def find_node(self, name: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while True:
            self.tick()
            now = time.monotonic()
            verdict = self.watch.verdict(ri.absolute_name(name), now)
            if verdict is False:
                w = self.watch
                print(f'ros2 daemon: {name} not found among {len(w.names)} nodes (unchanged '
                      f'for {w.quiet_for_s(now):.1f} s, up {now - self.started_s:.1f} s; '
                      f'{w.integrated} of {len(w.slots or ())} participants of the host '
                      f'seen)', flush=True)
            if verdict is not None:
                return verdict
            if time.monotonic() >= deadline:
                return False
            self.tick(0.02)

    def graph(self, spin_s: float) -> Dict[str, Any]:
        # The same rule as "Node not found": a daemon that just started has not heard from
        # every participant yet, and a list of nothing is not an answer.
        deadline = time.monotonic() + spin_s
        self.tick()
        while not self.watch.settled(time.monotonic()) and time.monotonic() < deadline:
            self.tick(0.02)
        return {'nodes': ri.full_node_names(self.node),
                'topics': [[n, list(t)] for n, t in
                           sorted(self.node.get_topic_names_and_types())]}

    def call(self, msg: Dict[str, Any]) -> Dict[str, Any]:
        from rclpy.serialization import deserialize_message, serialize_message

        timeout_s = float(msg['timeout'])
        if not self.find_node(msg['node'], timeout_s):
            return {'found': False}
        cls = ri.message_class(msg['type'])
        key = (msg['service'], msg['type'])
        if key not in self.clients:
            self.clients[key] = self.node.create_client(cls, msg['service'])
        client = self.clients[key]
        if not client.wait_for_service(timeout_sec=timeout_s):
            return {'found': False}
        req = deserialize_message(base64.b64decode(msg['request']), cls.Request)
        future = client.call_async(req)
        self.rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout_s)
        if not future.done() or future.result() is None:
            client.remove_pending_request(future)
            name = ri.absolute_name(msg['node'])
            return {'found': True, 'error': f"Exception while calling service of node '{name}'"}
        response = base64.b64encode(serialize_message(future.result())).decode()
        return {'found': True, 'response': response}

    def handle(self, msg: Dict[str, Any]) -> Dict[str, Any]:
        op = msg.get('op')
        if op == 'status':
            return {'pid': os.getpid(), 'uptime_s': time.monotonic() - self.started_s,
                    'domain_id': os.environ.get('ROS_DOMAIN_ID', '0')}
        if op == 'stop':
            self.running = False
            return {'stopped': True}
        if op == 'graph':
            return self.graph(float(msg.get('spin_time', ri.DEFAULT_SPIN_S)))
        if op == 'find_node':
            return {'found': self.find_node(msg['node'], float(msg['timeout']))}
        if op == 'call':
            return self.call(msg)
        return {'error': f'unknown request {op!r}'}


def _serve_one(daemon: _Daemon, conn: socket.socket) -> None:
    with conn:
        conn.settimeout(10.0)
        data = b''
        while not data.endswith(b'\n'):
            chunk = conn.recv(65536)
            if not chunk:
                return
            data += chunk
        try:
            answer = daemon.handle(json.loads(data))
        except Exception as exc:  # a bad request must not end the daemon
            answer = {'found': True, 'error': f'ros2 daemon: {type(exc).__name__}: {exc}'}
        conn.sendall(json.dumps(answer).encode() + b'\n')


def serve(sock_path: str, idle_s: float) -> int:
    """Run the daemon on ``sock_path`` until stopped, SIGTERM or ``idle_s`` without a request."""
    lock = open(sock_path + '.lock', 'w')
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return 0                        # another daemon of this domain runs
    daemon = _Daemon(idle_s)
    signal.signal(signal.SIGTERM, lambda *_: setattr(daemon, 'running', False))
    if os.path.exists(sock_path):
        os.unlink(sock_path)            # left by a daemon that was killed
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(sock_path)
    server.listen(16)
    print(f'ros2 daemon {os.getpid()}: domain {os.environ.get("ROS_DOMAIN_ID", "0")}, '
          f'{sock_path}, idle exit after {idle_s:.0f} s', flush=True)
    try:
        while daemon.running:
            daemon.tick()
            if select.select([server], [], [], 0.25)[0]:
                try:
                    _serve_one(daemon, server.accept()[0])
                except OSError as exc:      # a client that went away mid-request
                    print(f'ros2 daemon: request dropped ({exc})', flush=True)
                daemon.last_request_s = time.monotonic()
            elif time.monotonic() - daemon.last_request_s > daemon.idle_s:
                print('ros2 daemon: idle, exiting', flush=True)
                break
    finally:
        server.close()
        os.unlink(sock_path)
        daemon.node.destroy_node()
        daemon.rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    if len(sys.argv) == 4 and sys.argv[1] == '--serve':
        sys.exit(serve(sys.argv[2], float(sys.argv[3])))
    sys.exit("use 'ros2 daemon start|stop|status'")
