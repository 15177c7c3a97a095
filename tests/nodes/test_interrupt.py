"""Ctrl-C ends a node: also one that Python swallowed during its start (kcs_common.interrupt),
and one whose wake-up of an idle spin was lost (kcs_common.node_utils._spin).

Python drops a KeyboardInterrupt raised inside a ctypes callback ("Exception ignored ...");
numba's compiler calls back through ctypes while the model loads, so a Ctrl-C in the first
half second of `ros2 run kcs_sim simulator` could be lost and the node ran on. The first test
swallows one the same way, deterministically, in a process of its own.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.ros

# Each script starts as a program started from a terminal: Python's own SIGINT handler. A
# background job of a script (`cmd &`, no job control) inherits SIGINT ignored, and so does
# everything it starts: this suite, run that way, would hand that on to these processes.
TERMINAL = 'import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n'

SWALLOW = TERMINAL + textwrap.dedent('''
    import ctypes, os, signal, sys
    import kcs_sim                               # installs kcs_common.interrupt.record_sigint
    from kcs_common.node_utils import run_node

    @ctypes.CFUNCTYPE(None)
    def callback():
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(100000):                  # KeyboardInterrupt raised here is dropped
            pass

    callback()
    print('went on after the Ctrl-C', flush=True)

    def factory():
        print('factory called', flush=True)
        raise SystemExit(3)

    sys.exit(run_node(factory))
''')


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, env=dict(os.environ, PYTHONUNBUFFERED='1'))


def test_a_swallowed_ctrl_c_ends_the_node_before_it_starts():
    res = _python(SWALLOW)
    out = res.stdout + res.stderr
    assert 'went on after the Ctrl-C' in res.stdout and 'Exception ignored' in res.stderr, out
    assert 'interrupted (SIGINT) while starting: not started' in res.stderr, out
    assert 'factory called' not in out, out
    assert res.returncode == 0, out


def test_importing_kcs_sim_keeps_pythons_ctrl_c():
    """The handler kcs_sim installs raises KeyboardInterrupt, as Python's own does."""
    res = _python(TERMINAL + textwrap.dedent('''
        import os, signal, time
        import kcs_sim
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            print('KeyboardInterrupt')
    '''))
    assert res.stdout.strip() == 'KeyboardInterrupt' and res.returncode == 0, \
        res.stdout + res.stderr


def test_an_idle_node_looks_at_its_context_at_least_four_times_a_second():
    """run_node's spin never waits without a bound: a signal is seen by its handler only
    between two waits, and a context shut down under a wait (by rclpy's signal handlers)
    once left an idle wind node in rcl_wait until the SIGTERM 10 s later."""
    from kcs_common import node_utils

    class Context:
        def __init__(self):
            self.waits = 0

        def ok(self):
            return self.waits < 3          # shut down during the third wait

    class Executor:
        def __init__(self):
            self.context = Context()
            self.timeouts_s = []

        def spin_once(self, timeout_sec=None):
            self.timeouts_s.append(timeout_sec)
            self.context.waits += 1

    executor = Executor()
    node_utils._spin(executor)
    assert executor.timeouts_s == [node_utils.SPIN_WAKE_S] * 3, executor.timeouts_s
    assert 0 < node_utils.SPIN_WAKE_S <= 0.25


SIGNAL_IN_A_CALLBACK = TERMINAL + textwrap.dedent('''
    import os, signal, sys, time
    from std_msgs.msg import String
    from rclpy.node import Node
    from kcs_common.node_utils import run_node

    SIGNUMS = [getattr(signal, name) for name in sys.argv[1:]]

    class Node_(Node):
        def __init__(self):
            super().__init__('signal_in_a_callback')
            self.pub = self.create_publisher(String, 'chatter', 10)
            self.timer = self.create_timer(0.01, self.tick)
            self.ticks = 0

        def tick(self):
            self.ticks += 1
            if self.ticks == 1:
                for signum in SIGNUMS:           # a terminal's Ctrl-C under launch: twice
                    os.kill(os.getpid(), signum)
                time.sleep(0.05)                 # rclpy's handler would have run by now
                print(f'in the callback, context ok: {self.context.ok()}', flush=True)
                self.get_logger().info('a log line after the signal')
                self.pub.publish(String(data='after the signal'))

        def close(self):
            print(f'at close, context ok: {self.context.ok()}, ticks {self.ticks}', flush=True)

    sys.exit(run_node(Node_))
''')


@pytest.mark.parametrize('signals', [('SIGINT',), ('SIGTERM',), ('SIGINT', 'SIGINT')])
def test_a_signal_ends_the_spin_but_leaves_the_context_up_until_the_node_closed(signals):
    """A SIGINT or SIGTERM only asks the node to stop: the callback it lands in runs to its
    end with its context up (it may log and publish), the spin ends, and the node's close()
    still has its context (the simulator waits there for its last states to be acknowledged).
    rclpy's own handlers shut the context down at once, under the callback: a state in flight
    was lost, and a log line failed ('Failed to publish log message to rosout')."""
    res = subprocess.run([sys.executable, '-c', SIGNAL_IN_A_CALLBACK, *signals],
                         capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, PYTHONUNBUFFERED='1'))
    out = res.stdout + res.stderr
    assert 'in the callback, context ok: True' in res.stdout, out
    assert 'at close, context ok: True, ticks 1' in res.stdout, out   # no tick after the stop
    assert 'a log line after the signal' in res.stderr, out
    assert 'Failed to publish' not in out and 'Traceback' not in out, out
    assert res.returncode == 0, out
