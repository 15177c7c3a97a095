"""Remembers a Ctrl-C (SIGINT) that Python may have swallowed (no ROS here).

Python raises KeyboardInterrupt at whatever line the main thread is on when a SIGINT comes.
Inside a ctypes callback, a ``__del__`` or a weakref callback that exception is printed
("Exception ignored ...") and dropped, and the program goes on. Numba's compiler calls back
into Python through ctypes while it loads the model (llvmlite's object cache), so a Ctrl-C in
the first half second of a node's start could be lost: the node came up and ran on, and
``NodeProcess.stop`` waited 10 s for it before sending SIGTERM (1 of 22 start-up delays
tried, 2026-12-18). :func:`record_sigint` keeps Python's behaviour (it raises
KeyboardInterrupt) and remembers the signal, so that the node's main
(:func:`kcs_sim.node_utils.run_node`) can end a start that was interrupted.
"""
from __future__ import annotations

import signal
import threading

_seen = False


def note_sigint() -> None:
    """Remember that a SIGINT came (for a handler that does not raise)."""
    global _seen
    _seen = True


def sigint_seen() -> bool:
    """Whether a SIGINT came since this process imported kcs_sim."""
    return _seen


def _raise_and_remember(signum, frame) -> None:
    note_sigint()
    raise KeyboardInterrupt


def record_sigint() -> None:
    """Install the remembering handler, where Python's default one is in place (in the main
    thread only: Python lets no other thread set a handler). Behaviour is otherwise Python's."""
    if threading.current_thread() is threading.main_thread() \
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _raise_and_remember)
