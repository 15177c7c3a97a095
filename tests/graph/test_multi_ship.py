"""Several ships in one graph: two namespaced ship graphs (`__ns:=/ship1`, `/ship2`) in one ROS
domain, each with its own path, controller and simulator, in lockstep.

Ship 1 sails a short path under PD-ILOS (path, ilos, pd_controller, simulator and a recorder in
/ship1; its path node sets the start through /ship1/simulator/reset); ship 2 sails quadrant_1
under the DDPG agent (path, agent, simulator in /ship2; its simulator leaves the global /clock
to ship 1's). Each ship's track equals its in-process run to 1e-9 L, no message of one ship
reaches the other, nothing is published on the root namespace's /kcs topics, and ship 1's bag
holds its topics under their root names (read as any recording).
"""
from __future__ import annotations

import numpy as np
import pytest

import roskit

pytestmark = pytest.mark.ros

SHORT_PATH = roskit.SHORT_PATH_YAML.replace('name: short_test', 'name: short_ship1')


def _ns(ns: str) -> list:
    return ['-r', f'__ns:={ns}']


def _start_ship1(node_process, scenario_file, bag):
    """PD-ILOS ship in /ship1 with a recorder; the path node sets the start (reset service)."""
    ros = _ns('/ship1')
    # Step 0 waits for ILOS, PD, the recorder and this test's state subscriber.
    return [node_process('kcs_recording', 'recorder', ros_args=ros,
                         params={'output': str(bag)}),
            node_process('kcs_guidance', 'path', ros_args=ros,
                         params={'scenario': str(scenario_file)}),
            node_process('kcs_guidance', 'ilos', ros_args=ros, params={'use_sim_time': True}),
            node_process('kcs_guidance', 'pd_controller', ros_args=ros,
                         params={'use_sim_time': True}),
            node_process('kcs_sim', 'simulator', ros_args=ros,
                         params=dict(_start_params(scenario_file), wait_for_subscribers=4))]


def _start_params(scenario) -> dict:
    """The simulator's initial pose = the scenario's start (the reset then changes nothing, so
    the bag's state 0 is one state, not two)."""
    from kcs_guidance.paths import load_scenario
    from kcs_sim import constants as c

    sc = load_scenario(scenario)
    return {'initial_x_north_m': sc.start_x_L * c.L_M, 'initial_y_east_m': sc.start_y_L * c.L_M,
            'initial_heading_rad': sc.start_psi_rad}


def _start_ship2(node_process):
    """DDPG ship in /ship2 on quadrant_1; its simulator publishes no /clock."""
    ros = _ns('/ship2')
    return [node_process('kcs_guidance', 'path', ros_args=ros,
                         params={'scenario': 'quadrant_1'}),
            node_process('kcs_drl_agent', 'agent', ros_args=ros, params={'use_sim_time': True}),
            node_process('kcs_sim', 'simulator', ros_args=ros,
                         params=dict(_start_params('quadrant_1'), controller='ddpg',
                                     wait_for_subscribers=2, publish_clock=False))]


def _finished_step(status, states, node, procs) -> int:
    done = roskit.wait_until(lambda: status.last is not None and status.last.finished, 120,
                             executor=node.executor_)
    assert done, '\n'.join(p.output()[-800:] for p in procs)
    k_end = next(s.step for s in status.messages if s.finished)
    assert roskit.wait_until(lambda: any(s.step == k_end for s in states.messages), 20,
                             executor=node.executor_), (k_end, len(states))
    return k_end


def test_two_namespaced_ships_in_one_graph_equal_their_in_process_runs(node_process, ros_node,
                                                                       tmp_path):
    from kcs_interfaces.msg import GuidanceStatus, RudderCommand, ShipState
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.paths import load_scenario
    from kcs_guidance.runner import run_closed_loop
    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_HISTORY, QOS_STREAM

    scenario_file = tmp_path / 'short.yaml'
    scenario_file.write_text(SHORT_PATH)
    bag = tmp_path / 'ship1_bag'
    # States with history, as the recorder takes them: every step from 0 (a volatile reader
    # may drop state 0 when its side of the match completes late).
    col = {ns: {'state': roskit.Collector(ros_node, ShipState, ns + m.TOPIC_STATE, QOS_HISTORY),
                'rudder': roskit.Collector(ros_node, RudderCommand, ns + m.TOPIC_RUDDER,
                                           QOS_STREAM)}
           for ns in ('', '/ship1', '/ship2')}
    g1 = roskit.Collector(ros_node, GuidanceStatus, '/ship1' + m.TOPIC_GUIDANCE, QOS_HISTORY)
    a2 = roskit.Collector(ros_node, GuidanceStatus, '/ship2' + m.TOPIC_AGENT_STATUS,
                          QOS_HISTORY)
    procs1 = _start_ship1(node_process, scenario_file, bag)
    procs2 = _start_ship2(node_process)
    k1 = _finished_step(g1, col['/ship1']['state'], ros_node, procs1)
    k2 = _finished_step(a2, col['/ship2']['state'], ros_node, procs2)
    # One /clock in the graph: ship 2's simulator (publish_clock:=false) leaves it to ship 1's.
    assert ros_node.count_publishers(m.TOPIC_CLOCK) == 1
    procs1[-1].stop()
    procs2[-1].stop()
    # Each path node set its own ship's start through its own namespace's reset service.
    assert 'through /ship1/simulator/reset' in procs1[1].output(), procs1[1].output()[-800:]
    assert 'through /ship2/simulator/reset' in procs2[0].output(), procs2[0].output()[-800:]

    # Each ship equals its own controller's in-process run (lockstep is exact).
    sc1, sc2 = load_scenario(scenario_file), load_scenario('quadrant_1')
    ref1 = run_closed_loop(sc1, PDILOSController())
    ref2 = run_closed_loop(sc2, DDPGController.from_file())
    assert ref1.termination == ref2.termination == 'finished'
    seq1 = roskit.states_until(col['/ship1']['state'].messages, k1)
    seq2 = roskit.states_until(col['/ship2']['state'].messages, k2)
    assert [s.step for s in seq1] == list(range(k1 + 1))
    assert [s.step for s in seq2] == list(range(k2 + 1))
    for name, seq, ref in (('ship1 pd', seq1, ref1), ('ship2 ddpg', seq2, ref2)):
        x, y = roskit.assert_same_track(seq, ref)
        print(f'{name}: {len(seq)} states, max |graph - in-process| = '
              f'{max(np.abs(x - ref.x_L).max(), np.abs(y - ref.y_L).max()):.3g} L, '
              f"rms cte in process {ref.metrics['rms_cte_L']:.6f} L")
    # No cross-talk: each ship's simulator applied its own controller's commands only (the
    # state's controller field); the commands seen carry their own ship's source; the root
    # namespace's topics carry nothing.
    assert {s.controller for s in seq1} <= {'pd', 'none'}
    assert {s.controller for s in seq2} <= {'ddpg', 'none'}
    assert {c.source for c in col['/ship1']['rudder'].messages} <= {'pd'}
    assert {c.source for c in col['/ship2']['rudder'].messages} <= {'ddpg'}
    assert len(col['']['state']) == 0 and len(col['']['rudder']) == 0
    _assert_ship1_bag(ros_node, procs1[0], bag, col['/ship1']['state'].messages, ref1, k1)


def _assert_ship1_bag(ros_node, recorder, bag, states, ref, k_end):
    """Ship 1's recorder wrote every state of its own ship under /kcs/state, none of ship 2."""
    from bagkit import recorder_has

    from kcs_recording import bag_io
    from kcs_common import messages as m

    last_step = max(s.step for s in states)
    last_ns = m.stamp_to_ns(next(s for s in states if s.step == last_step).header.stamp)
    assert recorder_has(ros_node, m.TOPIC_STATE, last_ns, 60,
                        service='/ship1/recorder/status'), recorder.output()[-1500:]
    assert recorder.stop() == 0, recorder.output()[-1500:]
    run = bag_io.read_run(bag)
    assert m.TOPIC_STATE in run.topic_types and m.TOPIC_GUIDANCE in run.topic_types
    assert not any(t.startswith('/ship') for t in run.topic_types), run.topic_types
    assert run.path is not None
    n = k_end + 1
    assert list(run.state.step[:n]) == list(range(n))
    assert len(run.state) == last_step + 1
    np.testing.assert_allclose(run.state.x_L[:n], ref.x_L, atol=1e-9)
    np.testing.assert_allclose(run.state.y_L[:n], ref.y_L, atol=1e-9)
    assert set(run.state.controller) <= {'pd', 'none'}
