"""Test toolkit for headless ROS 2 tests: node processes, waiting on conditions, clean stops.

Used by every node and graph test of the project:
- `NodeProcess` (from kcs_experiments.processes, shared with the scenario runner): starts
  `ros2 run PKG EXE --ros-args ...` as a process in its own process group, logs its output
  to a file, and stops it with SIGINT, then SIGTERM, then SIGKILL, so that no orphan is left
  behind (a registry kills whatever a failing test left running).
- `wait_until(predicate, timeout_s, spin=node)`: spins an rclpy node (or just polls) until the
  condition holds; never a bare sleep.
- `Collector`: a subscription that keeps the messages it received.
- `ros2(*args)`: the `ros2` command, asked again while it answers 'Node not found'.
- `graph_view(node, topics)`: what the test's own node sees of the graph, for a failure's
  message (which nodes, how many publishers and subscribers on each topic).
- `forced_domain_id()`: the test process's domain when KCS_TEST_DOMAIN_ID forces one.
- `trigger_json(node, service)`: a std_srvs/Trigger ``~/status`` service's JSON answer (the
  recorder's, the simulator's); None when it does not answer in time.
"""
from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path
from typing import Callable

from kcs_experiments.processes import (NodeProcess, process_group_alive, ros2_command,  # noqa: F401
                               stop_all)

ROOT = Path(__file__).resolve().parents[1]
#: Lock files that reserve a ROS domain for one test process on this machine (held open by
#: tests/conftest.py while the process runs).
DOMAIN_LOCK_DIR = Path(os.environ.get('KCS_DOMAIN_LOCK_DIR', '/tmp/kcs_ros_domains'))


def forced_domain_id() -> str:
    """KCS_TEST_DOMAIN_ID, plus the worker's number under pytest-xdist (gw0 +0, gw1 +1, ...),
    so that each test process has a domain of its own; '' when none is forced (conftest then
    picks a free one)."""
    forced = os.environ.get('KCS_TEST_DOMAIN_ID', '')
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    if forced and worker.startswith('gw'):
        return str(int(forced) + int(worker[2:]))
    return forced


def ros2(*args: str, timeout_s: float = 60.0, tries: int = 5) -> subprocess.CompletedProcess:
    """``ros2 ARGS``, asked again (up to ``tries`` times) while it answers 'Node not found': a
    fresh CLI process may not have discovered a running node yet on a loaded machine, and
    gives up after its search time as ros2cli does (ros2_standin/introspect.py NODE_SEARCH_S)."""
    for _ in range(tries):
        res = subprocess.run([ros2_command(), *args], capture_output=True, text=True,
                             timeout=timeout_s)
        if 'Node not found' not in res.stderr:
            break
    return res


# A short two-leg scenario (about 14 L of path) that the node and graph tests sail.
SHORT_PATH_YAML = """\
name: short_test
description: "Two legs, about 14 L of path."
path:
  waypoints_L:
    - [6.0, 0.0]
    - [10.0, 6.0]
start: {x_L: 0.0, y_L: 1.0, psi_deg: 0.0, u_nd: 1.0}
"""


def trigger_json(node, service: str, timeout_s: float = 20.0):
    """Call the std_srvs/Trigger ``service`` from ``node`` (spinning its ``executor_``) and
    return the JSON of its answer; None if the service is not there or does not answer within
    ``timeout_s`` [s]."""
    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, service)
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            return None
        future = client.call_async(Trigger.Request())
        if not wait_until(future.done, timeout_s, executor=node.executor_):
            return None
        return json.loads(future.result().message)
    finally:
        node.destroy_client(client)


def wait_until(predicate: Callable[[], bool], timeout_s: float = 10.0, spin=None,
               executor=None, step_s: float = 0.05) -> bool:
    """Spin `spin` (a node) or `executor` until `predicate()` holds; False on timeout."""
    import rclpy

    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        if time.monotonic() > deadline:
            return False
        if executor is not None:
            executor.spin_once(timeout_sec=step_s)
        elif spin is not None:
            rclpy.spin_once(spin, timeout_sec=step_s)
        else:
            time.sleep(step_s)  # plain polling of a non-ROS condition


class Collector:
    """Subscribe to a topic and keep the messages received (in arrival order)."""

    def __init__(self, node, msg_type, topic: str, qos=10, raw: bool = False):
        self.messages: list = []
        self.sub = node.create_subscription(msg_type, topic, self.messages.append, qos,
                                            raw=raw)

    def __len__(self) -> int:
        return len(self.messages)

    @property
    def last(self):
        return self.messages[-1] if self.messages else None


def graph_view(node, topics) -> str:
    """The graph as ``node`` sees it: node names, and publishers/subscribers per topic.

    For the message of a failed wait: a wait that times out because two processes never
    matched reads differently from one where a process is missing from the graph.
    """
    names = sorted(f"{ns.rstrip('/')}/{name}" for name, ns in
                   node.get_node_names_and_namespaces())
    counts = ', '.join(f'{t}: {node.count_publishers(t)} pub / {node.count_subscribers(t)} sub'
                       for t in topics)
    return f'graph seen by {node.get_name()}: nodes {names}; {counts}'


def states_until(states, last_step: int) -> list:
    """One ShipState per step up to ``last_step``, in step order (re-offers of a step dropped)."""
    by_step = {s.step: s for s in states if s.step <= last_step}
    return [by_step[k] for k in sorted(by_step)]


def assert_same_track(seq, ref, atol_L: float = 1e-9):
    """The recorded states ``seq`` follow the in-process run ``ref`` (an EpisodeResult) to
    ``atol_L`` ship lengths, step for step; return their (x_L, y_L)."""
    import numpy as np

    from kcs_sim.constants import L_M

    x = np.array([s.x_north_m for s in seq]) / L_M
    y = np.array([s.y_east_m for s in seq]) / L_M
    assert len(x) == len(ref.x_L), (len(x), len(ref.x_L))
    np.testing.assert_allclose(x, ref.x_L, atol=atol_L)
    np.testing.assert_allclose(y, ref.y_L, atol=atol_L)
    return x, y
