"""Node processes started through `ros2 run`, stopped cleanly (no rclpy import).

Used by the scenario runner and by the tests: `NodeProcess` starts `ros2 run PKG EXE
--ros-args ...` in its own process group with its output in a log file, and `stop()` sends
SIGINT (SIGTERM where the node inherited SIGINT ignored), then SIGTERM, then SIGKILL to the
group, so that no orphan is left behind; a registry (`stop_all`) ends whatever is still
running. It works the same with the real ros2cli (where
`ros2 run` is a parent process of the node) and with the ros2_standin package (which execs the node).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Iterable, List, Optional, Sequence

_RUNNING: List['NodeProcess'] = []

#: The project's Fast DDS profile (see its comments): every discovery slot of a domain in the
#: initial peers, so that no participant of the graph is out of reach under LOCALHOST.
DDS_PROFILE = 'fastdds_localhost.xml'


def dds_profile_path() -> Optional[Path]:
    """The installed Fast DDS profile of kcs_common (the source tree's without an install)."""
    from kcs_common.share import share_file

    installed = share_file('kcs_common', 'config', DDS_PROFILE)
    if installed is not None:
        return installed
    source = Path(__file__).resolve().parents[2] / 'kcs_common' / 'config' / DDS_PROFILE
    return source if source.is_file() else None


def dds_environment(env: Optional[dict] = None) -> dict:
    """``env`` (default: os.environ) with the project's DDS settings where they are unset:
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and FASTRTPS_DEFAULT_PROFILES_FILE = the profile.

    A profile the user set is kept. Call before any rclpy context of the process exists.
    """
    out = dict(os.environ if env is None else env)
    out.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    profile = dds_profile_path()
    if profile is not None and not out.get('FASTRTPS_DEFAULT_PROFILES_FILE'):
        out['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
    return out


def ros2_command() -> str:
    """The `ros2` on PATH (the real ros2cli where it exists, else the ros2_standin package)."""
    exe = shutil.which('ros2')
    if exe is None:
        raise RuntimeError("no ros2 command on PATH: source env.sh (or /opt/ros/jazzy/setup.bash)")
    return exe


class NodeProcess:
    """A node started through `ros2 run`, in its own process group."""

    def __init__(self, package: str, executable: str, args: Sequence[str] = (),
                 ros_args: Sequence[str] = (), params: Optional[dict] = None,
                 log_dir: Optional[Path] = None, name: Optional[str] = None,
                 env: Optional[dict] = None):
        cmd = [ros2_command(), 'run', package, executable, *args]
        ros = list(ros_args)
        for key, value in (params or {}).items():
            ros += ['-p', f'{key}:={_param_text(value)}']
        if ros:
            cmd += ['--ros-args', *ros]
        self.cmd = cmd
        self.name = name or executable
        log_dir = Path(log_dir or os.environ.get('KCS_LOG_DIR', '/tmp/kcs_logs'))
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / f'{self.name}-{os.getpid()}-{len(_RUNNING)}.log'
        self._log = open(self.log_path, 'wb')
        full_env = dds_environment()
        full_env['PYTHONUNBUFFERED'] = '1'
        full_env.update(env or {})
        # exec keeps an ignored signal ignored (and resets a handled one to its default).
        self._sigint_ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        #: the signals stop() sent, in order (the first one ended a clean stop)
        self.signals_sent: List[int] = []
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=full_env,
                                     start_new_session=True)
        _RUNNING.append(self)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        """Everything the process wrote so far (stdout and stderr)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def _signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, timeouts_s: Iterable[float] = (10.0, 5.0, 5.0)) -> Optional[int]:
        """Stop with SIGINT, then SIGTERM, then SIGKILL; return the exit code.

        Where this process was started with SIGINT ignored (a background job of a script,
        `make demo &`), the node inherited that, and would not hear a SIGINT until its main
        sets a handler, a second or two into its start: the first signal is then SIGTERM, which
        every node of the project (kcs_common.node_utils.run_node) obeys as it does a Ctrl-C.
        """
        first = signal.SIGTERM if self._sigint_ignored else signal.SIGINT
        ladder = list(dict.fromkeys((first, signal.SIGTERM, signal.SIGKILL)))
        for sig, timeout in zip(ladder, timeouts_s):
            if self.proc.poll() is not None and not process_group_alive(self.proc.pid):
                break
            self.signals_sent.append(sig)
            self._signal_group(sig)
            if self._wait_group(timeout):
                break
        # Children of a `ros2 run` wrapper share the group: make sure none outlives it.
        self._signal_group(signal.SIGKILL)
        self._log.close()
        if self in _RUNNING:
            _RUNNING.remove(self)
        return self.proc.returncode

    def _wait_group(self, timeout_s: float) -> bool:
        """Wait until the process and every other one of its group ended; False at the
        timeout [s]. The real ros2cli's `ros2 run` is a parent that a SIGTERM ends at once,
        while its node still closes (a recorder finishing its bag): the SIGKILL that clears
        the group must wait for the node, not only for its parent."""
        deadline = time.monotonic() + timeout_s
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return False
        while process_group_alive(self.proc.pid):
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.02)
        return True

    def wait_exit(self, timeout_s: float) -> Optional[int]:
        """Wait for the process to end by itself; None if it is still running."""
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def __enter__(self) -> 'NodeProcess':
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _param_text(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_param_text(v) for v in value) + ']'
    return str(value)


def stop_all() -> List[str]:
    """Stop every process still registered; return the names of those that were left."""
    left = [p.name for p in _RUNNING if p.alive()]
    for p in list(_RUNNING):
        p.stop(timeouts_s=(2.0, 2.0, 2.0))
    return left


def process_group_alive(pgid: int) -> bool:
    """True if any process of the group is still alive (zombies excepted)."""
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
        except OSError:
            continue
        # Fields after the command name in parentheses: state, ppid, pgrp, ...
        fields = stat.rsplit(')', 1)[1].split()
        if int(fields[2]) == pgid and fields[0] != 'Z':
            return True
    return False
