"""Remembers a Ctrl-C (SIGINT) or SIGTERM that asked this process to stop (no ROS here).

Python raises KeyboardInterrupt at whatever line the main thread is on when a SIGINT comes.
Inside a ctypes callback, a ``__del__`` or a weakref callback that exception is printed
("Exception ignored ...") and dropped, and the program goes on. Numba's compiler calls back
into Python through ctypes while it loads the model (llvmlite's object cache), so a Ctrl-C in
the first half second of a node's start could be lost: the node came up and ran on, and
``NodeProcess.stop`` waited 10 s for it before sending SIGTERM (1 of 22 start-up delays
tried). :func:`record_sigint` keeps Python's behaviour (it raises
KeyboardInterrupt) and remembers the signal, so that the node's main
(:func:`kcs_common.node_utils.run_node`) can end a start that was interrupted.

Once the node runs, ``run_node``'s own handlers (:func:`note_stop`) only remember the signal:
the node's spin sees it within a wait and ends, and the node finishes (its last messages
delivered, its files closed) with its ROS context still up. rclpy's handlers, which shut the
context down at once under whatever the node was doing, are not installed.
"""
from __future__ import annotations

import signal
import threading

_stop_signum = None     # the first SIGINT or SIGTERM that came (None: none yet)


def note_stop(signum: int) -> None:
    """Remember a SIGINT or SIGTERM that asks the process to stop; the first one is kept, a
    repeat changes nothing (a terminal's Ctrl-C under ros2 launch reaches a node twice: from
    the terminal and from launch)."""
    global _stop_signum
    if _stop_signum is None:
        _stop_signum = signum


def stop_requested() -> bool:
    """Whether a SIGINT or SIGTERM asked this process to stop since kcs_sim was imported."""
    return _stop_signum is not None


def stop_signal_name() -> str:
    """The name of the signal that asked to stop ('' when none did)."""
    return signal.Signals(_stop_signum).name if _stop_signum is not None else ''


def _raise_and_remember(signum, frame) -> None:
    note_stop(signum)
    raise KeyboardInterrupt


def record_sigint() -> None:
    """Install the remembering handler, where Python's default one is in place (in the main
    thread only: Python lets no other thread set a handler). Behaviour is otherwise Python's."""
    if threading.current_thread() is threading.main_thread() \
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _raise_and_remember)
