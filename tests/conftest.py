"""Shared fixtures: a session-private ROS domain on loopback, an rclpy context, node processes."""
from __future__ import annotations

import atexit
import os
import shutil
import signal
import sys
import tempfile
from pathlib import Path

import pytest

# Python's own Ctrl-C, also when this session was started as a background job of a script
# (`make test &`, no job control: bash starts it with SIGINT ignored). An ignored SIGINT is
# inherited by every node process the tests start, which then ignores NodeProcess.stop's
# SIGINT until its main has a handler in place: a node stopped in its first second waited 10 s
# for the SIGTERM (2 such stops in one suite run started that way). A handler of
# Python's is reset to the default by exec, so the nodes start with a SIGINT that works.
# (NodeProcess.stop now sends SIGTERM first to a node that inherited SIGINT ignored; this
# keeps the tests' nodes as they are when started from a terminal.)
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
# The repository root, for the `training` package (as `python -m training.train` sees it).
sys.path.insert(1, str(ROOT))

# DDS stays on this machine, and this test session gets a domain of its own (inherited by every
# node process it starts) so that parallel runs do not hear each other. Set before any rclpy use.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('MPLBACKEND', 'Agg')
# A measuring command run by a test writes its figures to a folder of this session, never
# over the generated results in docs/results (kcs_common.results).
os.environ['KCS_RESULTS_DIR'] = tempfile.mkdtemp(prefix='kcs_results_')
atexit.register(shutil.rmtree, os.environ['KCS_RESULTS_DIR'], True)

import roskit  # noqa: E402
from kcs_experiments.processes import dds_environment  # noqa: E402

# The project's Fast DDS profile (every discovery slot reachable), for this process too.
os.environ.update(dds_environment())

DOMAIN_LOCK_DIR = roskit.DOMAIN_LOCK_DIR
_domain_lock = None


def _reserve_domain(domain: int) -> bool:
    """Take the machine-wide lock of ``domain`` for this session (False if another has it).

    A graph probe alone cannot tell: another session between two graph tests shows no node.
    """
    import fcntl

    global _domain_lock
    DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    fd = open(DOMAIN_LOCK_DIR / f'{domain}.lock', 'w')
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fd.close()
        return False
    if _domain_lock is not None:
        _domain_lock.close()
    _domain_lock = fd
    return True


def _free_domain_id() -> int:
    """A ROS domain (1..100) in which no other participant is seen on this machine."""
    import random
    import time

    import rclpy
    from rclpy.context import Context

    candidates = list(range(1, 101))
    random.Random(os.getpid()).shuffle(candidates)
    for domain in candidates[:40]:
        if not _reserve_domain(domain):
            continue   # another test session of this machine holds it
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        try:
            node = rclpy.create_node('_kcs_domain_probe', context=context,
                                     start_parameter_services=False)
            deadline = time.monotonic() + 1.5   # discovery on loopback takes several 100 ms
            busy = False
            while time.monotonic() < deadline and not busy:
                busy = len(node.get_node_names()) > 1
                time.sleep(0.05)  # polling the graph, not waiting for a test condition
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        if not busy:
            return domain
    return candidates[0]   # nothing free: say so in the header (domain shared)


# This session's own domain, inherited by every node process it starts, so that parallel runs
# (another test session or test process, a demo) do not hear each other. KCS_TEST_DOMAIN_ID
# forces one.
os.environ['ROS_DOMAIN_ID'] = roskit.forced_domain_id() or str(_free_domain_id())


def pytest_collection_modifyitems(config, items):
    """The soaks run only when the mark expression names them (``-m soak``): minutes each."""
    if 'soak' in (config.getoption('markexpr') or ''):
        return
    soaks = [item for item in items if item.get_closest_marker('soak')]
    if soaks:
        config.hook.pytest_deselected(items=soaks)
        items[:] = [item for item in items if not item.get_closest_marker('soak')]


def pytest_report_header(config):
    # Under pytest-xdist this is the controller, which runs no test: each worker has a domain of
    # its own (a free one, or KCS_TEST_DOMAIN_ID + its number).
    workers = getattr(config.option, 'numprocesses', None)
    domain = (f"ROS_DOMAIN_ID one per test process ({workers} workers)" if workers else
              f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}")
    return (f"{domain} "
            f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']} "
            f"FASTRTPS_DEFAULT_PROFILES_FILE={os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE')}")


# The `ros2` front-end's graph daemon (ros2_standin/daemon.py) that a test starts by a `ros2 param`
# call exits soon after the suite even if the stop below were missed.
os.environ.setdefault('KCS_ROS2_DAEMON_IDLE_S', '300')


def _stop_ros2_daemon() -> None:
    """Stop the graph daemon of this session's domain (the front-end's or ros2cli's)."""
    import shutil
    import subprocess

    if shutil.which('ros2'):
        subprocess.run(['ros2', 'daemon', 'stop'], capture_output=True, timeout=60)


@pytest.fixture(scope='session', autouse=True)
def _no_node_left_running():
    """After the last test of this test process: every node process it started has stopped.
    A failure here is an error of that test's teardown, so it fails the run under pytest-xdist
    too (a worker's exit status of its own is not the run's)."""
    yield
    left = roskit.stop_all()
    if left:
        pytest.fail(f'node processes left running after the suite (now killed): {left}')


def pytest_sessionfinish(session, exitstatus):
    _stop_ros2_daemon()
    roskit.stop_all()      # after an interrupted run too, where the fixture above never ended


def pytest_unconfigure(config):
    # The domain is this session's until every node of it has stopped (sessionfinish, above);
    # closed here, not left to the interpreter's exit (a ResourceWarning there).
    if _domain_lock is not None:
        _domain_lock.close()


@pytest.fixture
def rclpy_context():
    """An initialised rclpy Context of its own, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def ros_node(rclpy_context, request):
    """A test node (with its own single-threaded executor as `node.executor_`)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    name = 'test_' + ''.join(c if c.isalnum() else '_' for c in request.node.name)[:50]
    node = rclpy.create_node(name, context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    node.executor_ = executor
    try:
        yield node
    finally:
        executor.remove_node(node)
        node.destroy_node()


@pytest.fixture
def node_process(tmp_path):
    """Factory: start nodes through `ros2 run`; all are stopped when the test ends."""
    started = []

    def start(package, executable, **kwargs):
        kwargs.setdefault('log_dir', tmp_path)
        proc = roskit.NodeProcess(package, executable, **kwargs)
        started.append(proc)
        return proc

    yield start
    for proc in started:
        proc.stop()
