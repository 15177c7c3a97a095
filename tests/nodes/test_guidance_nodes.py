"""Node tests of path, ilos and pd_controller with the simulator, in lockstep."""
from __future__ import annotations

import math

import numpy as np
import pytest

import roskit

pytestmark = pytest.mark.ros

SHORT_PATH = roskit.SHORT_PATH_YAML


def _start_graph(node_process, scenario_file, extra_sim=None):
    from kcs_guidance.paths import load_scenario
    from kcs_sim import constants as c

    sc = load_scenario(scenario_file)
    sim_params = {'initial_x_north_m': sc.start_x_L * c.L_M,
                  'initial_y_east_m': sc.start_y_L * c.L_M,
                  'initial_heading_rad': sc.start_psi_rad}
    # Hold step 0 until ILOS, PD and the test's own state subscriber are matched: the test
    # process may discover the graph later than the nodes discover each other.
    sim_params['wait_for_subscribers'] = 3
    sim_params.update(extra_sim or {})
    procs = [node_process('kcs_guidance', 'path', params={'scenario': str(scenario_file)}),
             node_process('kcs_guidance', 'ilos', params={'use_sim_time': True}),
             node_process('kcs_guidance', 'pd_controller', params={'use_sim_time': True}),
             node_process('kcs_sim', 'simulator', params=sim_params)]
    return sc, procs


def test_pd_ilos_graph_completes_a_short_path_and_equals_in_process(node_process, ros_node,
                                                                    tmp_path):
    from kcs_interfaces.msg import GuidanceStatus, ShipState
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.metrics import compute_metrics
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY

    scenario_file = tmp_path / 'short.yaml'
    scenario_file.write_text(SHORT_PATH)
    # With history: a volatile reader may drop state 0 when its side of the DDS match
    # completes after the simulator's side counted it (CI once).
    states = roskit.Collector(ros_node, ShipState, m.TOPIC_STATE, QOS_HISTORY)
    guidance = roskit.Collector(ros_node, GuidanceStatus, m.TOPIC_GUIDANCE, QOS_HISTORY)
    sc, procs = _start_graph(node_process, scenario_file)
    done = roskit.wait_until(lambda: guidance.last is not None and guidance.last.finished, 60,
                             executor=ros_node.executor_)
    assert done, '\n'.join(p.output()[-800:] for p in procs)
    k_end = next(g.step for g in guidance.messages if g.finished)
    assert roskit.wait_until(lambda: any(s.step == k_end for s in states.messages), 10,
                             executor=ros_node.executor_), \
        (k_end, len(states), max((s.step for s in states.messages), default=None))
    # The simulator follows the active controller's status and holds at the end (default):
    # at most the one step it may take before the finished status reaches it.
    assert roskit.wait_until(lambda: 'path finished at step' in procs[-1].output(), 20,
                             executor=ros_node.executor_), procs[-1].output()[-1500:]
    assert 'at_path_end=hold' in procs[-1].output() and procs[-1].alive()
    # Its ~/status names the last state it published, which the scenario runner waits for
    # before it stops anything: k_end or the one step after, and it reaches a listener.
    sim = roskit.trigger_json(ros_node, '/simulator/status')
    assert sim is not None and sim['halted'] and sim['controller'] == 'pd', sim
    assert sim['step'] in (k_end, k_end + 1), (sim, k_end)
    assert roskit.wait_until(lambda: any(s.step == sim['step'] for s in states.messages), 10,
                             executor=ros_node.executor_), (sim, len(states))
    last = next(s for s in states.messages if s.step == sim['step'])
    assert m.stamp_to_ns(last.header.stamp) == sim['stamp_ns']
    assert max(s.step for s in states.messages) == sim['step']
    procs[-1].stop()
    seq = roskit.states_until(states.messages, k_end)
    assert [s.step for s in seq] == list(range(k_end + 1))
    assert all(s.controller in ('pd', 'none') for s in seq)
    assert seq[-1].command_timeouts == 0
    # The same controller in process gives the same trajectory (lockstep is exact).
    ref = run_closed_loop(sc, PDILOSController())
    assert ref.termination == 'finished'
    x, y = roskit.assert_same_track(seq, ref)
    t = np.array([m.stamp_to_seconds(s.header.stamp) for s in seq])
    rudder = np.array([s.rudder_angle_rad for s in seq])
    got = compute_metrics(t, x, y, rudder, sc.waypoints_L, sc.start_xy_L)
    assert got['rms_cte_L'] == pytest.approx(ref.metrics['rms_cte_L'], abs=1e-9)
    assert got['completed']
    # The guidance status is sane: the ship ends within 0.5 L of the last waypoint.
    last = seq[-1]
    assert math.hypot(last.x_north_m / c.L_M - 10.0, last.y_east_m / c.L_M - 6.0) < 0.5


def test_ilos_refuses_a_bad_path_and_keeps_the_previous_one(node_process, ros_node, tmp_path):
    from kcs_interfaces.msg import GuidanceStatus, WaypointPath
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_LATCHED, QOS_HISTORY

    scenario_file = tmp_path / 'short.yaml'
    scenario_file.write_text(SHORT_PATH)
    guidance = roskit.Collector(ros_node, GuidanceStatus, m.TOPIC_GUIDANCE, QOS_HISTORY)
    # Sailing on past the end of the short path: guidance must keep coming after the bad paths.
    sc, procs = _start_graph(node_process, scenario_file,
                             {'wait_for_subscribers': 2, 'at_path_end': 'continue'})
    ilos = procs[1]
    assert roskit.wait_until(lambda: len(guidance) > 3, 60, executor=ros_node.executor_), \
        ilos.output()
    pub = ros_node.create_publisher(WaypointPath, m.TOPIC_PATH, QOS_LATCHED)
    bad = [WaypointPath(name='zero_segment', x_north_m=[100.0, 100.0], y_east_m=[0.0, 0.0]),
           WaypointPath(name='nan', x_north_m=[float('nan')], y_east_m=[0.0]),
           WaypointPath(name='ragged', x_north_m=[1.0, 2.0], y_east_m=[0.0])]
    for msg in bad:
        pub.publish(msg)
        assert roskit.wait_until(lambda: f"refused path '{msg.name}'" in ilos.output(), 20,
                                 executor=ros_node.executor_), ilos.output()
    n = len(guidance)
    assert roskit.wait_until(lambda: len(guidance) > n + 3, 30, executor=ros_node.executor_)
    # Still guiding along the original first leg (north from (0, 1 L)): waypoint index 0 or 1.
    assert guidance.last.active_waypoint_index in (0, 1)
    assert ilos.alive()


def test_path_node_refuses_an_invalid_scenario_file(node_process, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(SHORT_PATH.replace('[10.0, 6.0]', '[6.0, 0.0]'))   # zero-length segment
    proc = node_process('kcs_guidance', 'path', params={'scenario': str(bad)})
    assert proc.wait_exit(30) == 2
    out = proc.output()
    assert 'bad.yaml' in out and "invalid parameter 'scenario'" in out


def test_path_node_names_the_known_scenarios_once_for_a_bad_name(node_process):
    from kcs_guidance.paths import list_scenarios

    proc = node_process('kcs_guidance', 'path', params={'scenario': 'no_such_case'})
    assert proc.wait_exit(30) == 2
    out = proc.output()
    assert "invalid parameter 'scenario'" in out and 'no_such_case' in out, out
    assert out.count('known:') == 1, out
    for name in list_scenarios():
        assert out.count(f' {name},') + out.count(f' {name})') == 1, (name, out)
