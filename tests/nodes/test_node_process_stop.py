"""NodeProcess.stop: the signal a node can hear first, and no SIGKILL while a node closes.

A fake `ros2` on PATH stands for the real ros2cli's `ros2 run`: a parent process of the node
in the node's process group, which a SIGTERM ends at once. Its "node" (a Python child) takes a
second to close after SIGINT or SIGTERM, as a recorder finishing its bag does, and then writes
a marker file. No ROS here: only processes and signals.
"""
from __future__ import annotations

import os
import signal
import sys
import textwrap
import time

import pytest

from kcs_experiments.processes import NodeProcess, process_group_alive

NODE = textwrap.dedent('''
    import signal, sys, time
    def close(signum, frame):
        time.sleep(1.0)                      # finishing a bag
        open(sys.argv[1], 'w').write(signal.Signals(signum).name)
        sys.exit(0)
    signal.signal(signal.SIGINT, close)
    signal.signal(signal.SIGTERM, close)
    open(sys.argv[2], 'w').write('up')
    time.sleep(60)
''')


@pytest.fixture
def fake_ros2(tmp_path, monkeypatch):
    """`ros2 run PKG EXE`: a shell that starts the node in its group and waits for it."""
    (tmp_path / 'node.py').write_text(NODE)
    script = tmp_path / 'bin' / 'ros2'
    script.parent.mkdir()
    script.write_text(f'#!/bin/bash\n"{sys.executable}" "{tmp_path}/node.py" '
                      f'"{tmp_path}/closed" "{tmp_path}/up" &\nwait\n')
    script.chmod(0o755)
    monkeypatch.setenv('PATH', f'{script.parent}:' + os.environ['PATH'])
    return tmp_path


def _start_and_stop(tmp_path) -> NodeProcess:
    proc = NodeProcess('pkg', 'exe', log_dir=tmp_path / 'logs')
    for _ in range(600):                     # until the node is up (at most 60 s)
        if (tmp_path / 'up').exists():
            break
        time.sleep(0.1)
    assert (tmp_path / 'up').exists(), proc.output()
    proc.stop()
    return proc


def test_stop_waits_for_the_node_to_close_after_its_parent_ended(fake_ros2):
    """SIGINT first; the shell parent may end before its node: the group's SIGKILL waits."""
    proc = _start_and_stop(fake_ros2)
    assert proc.signals_sent == [signal.SIGINT], proc.signals_sent
    assert (fake_ros2 / 'closed').read_text() == 'SIGINT'      # closed, not killed
    assert not process_group_alive(proc.pid)


def test_a_node_started_with_sigint_ignored_is_stopped_with_sigterm(fake_ros2):
    """Started from a background job (SIGINT ignored, inherited through exec), a node hears
    no SIGINT until its main sets a handler: stop() sends SIGTERM first, which ends the
    shell parent at once, and still waits for the node to close."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        proc = NodeProcess('pkg', 'exe', log_dir=fake_ros2 / 'logs')
    finally:
        signal.signal(signal.SIGINT, previous)
    proc.stop()        # at once: the node may not even be up, and a SIGTERM still ends it
    assert proc.signals_sent == [signal.SIGTERM], proc.signals_sent
    assert not process_group_alive(proc.pid)


def test_a_node_started_with_sigint_ignored_closes_on_the_sigterm(fake_ros2):
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        proc = _start_and_stop(fake_ros2)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert proc.signals_sent == [signal.SIGTERM], proc.signals_sent
    assert (fake_ros2 / 'closed').read_text() == 'SIGTERM'     # the parent died; the node closed
    assert not process_group_alive(proc.pid)
