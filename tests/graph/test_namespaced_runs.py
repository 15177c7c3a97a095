"""`run_scenario --namespace`: whole recorded scenario graphs side by side in one ROS domain.

Lockstep (the module's fixture): three `ros2 run kcs_experiments run_scenario` processes at the
same time in this session's domain: quadrant_1 under PD-ILOS in the root namespace, the same
scenario and controller in /ship1, and quadrant_2 under the DDPG agent in /ship2. Each must
complete; each bag must equal its in-process run (`run_closed_loop`) to 1e-9 L, state for
state, with one state per simulator step (nothing lost) and one /clock per state (each ship has
its own clock: a clock of another ship in a bag would add messages and send it back); the
/ship1 bag must read, compare and label like the root run's (same topics, same metrics).

Replay: /ship1's bag replays into /ship3 and into the root at the same time, each beside a
recorder of its own namespace; each new bag holds the same messages (CDR bytes) at the same
bag times as the original.

Real time: two namespaced ships at once (quadrant_1 under PD-ILOS in /ship1, quadrant_2 under
DDPG in /ship2) at 50x real time; both complete, nothing reaches the root namespace, each track equals the
in-process run with the same late steps (read from the bag; tests/late_steps.py) to 1e-9 L,
and so does its RMS cross-track error; its difference from the plain lockstep run's, which
depends on how many steps the machine's load made late, is printed.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import roskit

pytestmark = pytest.mark.ros

#: (namespace, scenario, controller) of the lockstep runs started at once.
LOCKSTEP_RUNS = {'root': ('', 'quadrant_1', 'pd'),
                 'ship1': ('/ship1', 'quadrant_1', 'pd'),
                 'ship2': ('/ship2', 'quadrant_2', 'ddpg')}
RUN_TIMEOUT_S = 240.0


def _start_run(name: str, ns: str, scenario: str, controller: str, out: Path, log_dir: Path,
               extra=()) -> roskit.NodeProcess:
    args = ['--scenario', scenario, '--controller', controller, '--out', str(out),
            '--attempts', '1', *extra]
    if ns:
        args += ['--namespace', ns]
    return roskit.NodeProcess('kcs_experiments', 'run_scenario', args=args, log_dir=log_dir,
                              name=f'run_scenario_{name}', env={'KCS_LOG_DIR': str(log_dir)})


def _run_all(runs: dict, folder: Path, extra=(), executor=None) -> dict:
    """Start every run at once, wait for each to end (spinning ``executor`` meanwhile);
    {name: (bag, run.yaml)}."""
    logs = folder / 'logs'
    procs = {name: _start_run(name, ns, sc, ctrl, folder / name, logs, extra)
             for name, (ns, sc, ctrl) in runs.items()}
    try:
        roskit.wait_until(lambda: not any(p.alive() for p in procs.values()), RUN_TIMEOUT_S,
                          executor=executor)
        out = {}
        for name, proc in procs.items():
            code = proc.wait_exit(1.0)
            assert code == 0, f'{name}: exit {code}\n{proc.output()[-3000:]}'
            summary = yaml.safe_load((folder / name / 'run.yaml').read_text())
            out[name] = (folder / name, summary)
        return out
    finally:
        for proc in procs.values():
            proc.stop()


@pytest.fixture(scope='module')
def lockstep_runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp('ns_runs')
    return _run_all(LOCKSTEP_RUNS, folder / 'runs')


def _clock_s(bag: Path) -> list:
    """The /clock times of ``bag`` in recorded order [s]."""
    from kcs_recording import bag_io
    from kcs_common import messages as m

    return [bag_io.cdr_time_ns(data) * 1e-9
            for _, _, _, data in bag_io.iter_raw(bag, [m.TOPIC_CLOCK])]


def _in_process(scenario: str, controller: str):
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop

    ref = run_closed_loop(scenario, PDILOSController() if controller == 'pd'
                          else DDPGController.from_file())
    assert ref.termination == 'finished'
    return ref


def test_namespaced_runs_at_once_equal_their_in_process_runs(lockstep_runs):
    from kcs_experiments.comparison.loading import analyse_run
    from kcs_recording import bag_io
    from kcs_common import messages as m

    analysed = {}
    for name, (ns, scenario, controller) in LOCKSTEP_RUNS.items():
        bag, summary = lockstep_runs[name]
        assert summary['completed'] and summary['end_reason'] == 'finished', summary
        assert summary.get('namespace', '') == ns
        info, run = bag_io.open_bag(bag), bag_io.read_run(bag)
        assert not any(t.startswith('/ship') for t in info.topic_types), info.topic_types
        n = summary['steps'] + 1                       # states 0..steps, none lost
        assert run.state.step.tolist() == list(range(n)), (name, len(run.state), n)
        # Its own clock only, and all of it: after the start (step 0, offered until every node
        # listens), one Clock per step at the step's time, in order; another ship's clock (the
        # same step times) would repeat times. /clock keeps its history as the state does, so
        # a recorder whose /clock subscription matched steps late (CI once: 7 steps) still
        # records the first ticks.
        clock_s = np.array([t for t in _clock_s(bag) if t > 0.0])
        own_s = run.state.time_s[1:]
        assert len(clock_s) == len(own_s) and np.all(np.diff(clock_s) > 0), \
            (name, len(clock_s), len(own_s), clock_s[:5])
        np.testing.assert_allclose(clock_s, own_s, atol=1e-9)
        # The in-process run ends at the step the controller says finished (the graph's
        # simulator may take one more step before it hears it).
        ref = _in_process(scenario, controller)
        status = run.status[m.STATUS_TOPIC_OF[controller]]
        k_end = int(status.step[np.argmax(status.finished)])
        assert status.finished.any() and len(ref.x_L) == k_end + 1 and k_end + 1 <= n, \
            (name, len(ref.x_L), k_end, n)
        np.testing.assert_allclose(run.state.x_L[:k_end + 1], ref.x_L, atol=1e-9)
        np.testing.assert_allclose(run.state.y_L[:k_end + 1], ref.y_L, atol=1e-9)
        assert set(run.state.controller) <= {controller, 'none'}, set(run.state.controller)
        analysed[name] = result = analyse_run(bag)
        assert result.completed and result.controller == controller
        assert result.metrics['rms_cte_L'] == pytest.approx(ref.metrics['rms_cte_L'],
                                                            rel=1e-9, abs=1e-12)
        gap_L = max(np.abs(run.state.x_L[:k_end + 1] - ref.x_L).max(),
                    np.abs(run.state.y_L[:k_end + 1] - ref.y_L).max())
        print(f"{name} ({ns or '/'}, {scenario}, {controller}): {n} states, "
              f"max |bag - in-process| = {gap_L:.3g} L, "
              f"RMS {result.metrics['rms_cte_L']:.6f} L, wall {summary['wall_time_s']:.1f} s")
    # /ship1 reads and compares like the root run of the same scenario.
    root, ship1 = analysed['root'], analysed['ship1']
    assert (ship1.path, ship1.wind, ship1.controller) == (root.path, root.wind, root.controller)
    assert ship1.metrics == root.metrics
    assert set(bag_io.open_bag(lockstep_runs['ship1'][0]).topic_types) == \
        set(bag_io.open_bag(lockstep_runs['root'][0]).topic_types)


def test_compare_reads_namespaced_runs_beside_a_root_run(lockstep_runs, tmp_path):
    from kcs_experiments.compare import main as compare_main

    runs_dir = lockstep_runs['root'][0].parent
    out = tmp_path / 'report'
    assert compare_main(['--runs', str(runs_dir), '--out', str(out)]) == 0
    cases = {Path(c['bag']).name: c for c in json.loads((out / 'summary.json').read_text())[
        'cases']}
    assert set(cases) == set(LOCKSTEP_RUNS), cases
    for name, (_, scenario, controller) in LOCKSTEP_RUNS.items():
        case = cases[name]
        assert (case['path'], case['controller'], case['completed']) == (scenario, controller,
                                                                         True), case
        assert case['labels_from'] == 'run.yaml'
    same = ('rms_cte_L', 'max_cte_L', 'mean_abs_rudder_deg', 'time_s', 'n_samples')
    assert {k: cases['ship1'][k] for k in same} == {k: cases['root'][k] for k in same}


# --- replay of a namespaced recording -----------------------------------------------------
def _recorded_counts(node, service: str) -> dict:
    status = roskit.trigger_json(node, service)
    return {} if status is None else {t: v.get('count', 0)
                                      for t, v in status['topics'].items() if v.get('count')}


def _raw_messages(bag: Path) -> list:
    """Sorted (bag time ns, topic, type, CDR bytes) of every message of ``bag``."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return sorted((stamp, conn.topic, conn.msgtype, bytes(raw))
                      for conn, stamp, raw in reader.messages())


def test_a_namespaced_recording_replays_into_other_namespaces_identically(
        lockstep_runs, node_process, ros_node, tmp_path):
    """/ship1's bag replayed into /ship3 and into the root at once, each re-recorded by a
    recorder of its namespace: both new bags equal the original (bytes and bag times). The
    wait is on what each recorder wrote (the replay is over in about a second)."""
    from kcs_recording import bag_io

    bag = lockstep_runs['ship1'][0]
    want = bag_io.open_bag(bag).topic_counts
    start = {'bag': str(bag), 'rate': 50.0, 'wait_for_subscribers': 1, 'start_delay_s': 60.0}
    targets = {'/ship3': tmp_path / 'ship3', '': tmp_path / 'root'}
    recs, reps = {}, {}
    for ns, out in targets.items():
        from kcs_experiments.scenario_runner import namespace_ros_args
        ros = namespace_ros_args(ns)
        recs[ns] = node_process('kcs_recording', 'recorder', ros_args=ros,
                                params={'output': str(out)}, name=f'recorder{ns or "_root"}'
                                .replace('/', '_'))
        reps[ns] = node_process('kcs_recording', 'replay', ros_args=ros, params=start,
                                name=f'replay{ns or "_root"}'.replace('/', '_'))
    for ns, out in targets.items():
        service = ns + '/recorder/status'
        done = roskit.wait_until(lambda: _recorded_counts(ros_node, service) == want, 120,
                                 executor=ros_node.executor_)
        assert done, (ns, _recorded_counts(ros_node, service), want,
                      reps[ns].output()[-1500:], recs[ns].output()[-1500:])
        assert reps[ns].wait_exit(60) == 0, reps[ns].output()[-1500:]
        assert 'starting without' not in reps[ns].output(), reps[ns].output()[-1500:]
    for ns in targets:
        assert recs[ns].stop() == 0, recs[ns].output()[-1500:]
    original = _raw_messages(bag)
    for ns, out in targets.items():
        again = _raw_messages(out)
        assert len(again) == len(original), (ns, len(again), len(original))
        assert again == original, ns
    print(f'replayed {len(original)} messages of {bag.name} into /ship3 and / identically')


# --- several ships in real time -----------------------------------------------------------
#: The check that holds on any machine (tests/late_steps.py): a real-time step applies the
#: controller's latest answer at the wall tick, so an answer that comes after the tick is
#: applied one step (or more) late; the in-process run with the same steps late as the bag's
#: must equal the real-time run to TRACK_ATOL_L, and so must the RMS cross-track error the
#: comparison reads from the bag (1e-9 relative); with no step late, it must equal the plain
#: lockstep run's too. Against the lockstep run with steps late there is no bound that holds
#: on any machine, so the difference is printed: `python3 tools/late_step_sensitivity.py`
#: runs the ellipse in process with one step late, at every other step: PD-ILOS's RMS changes
#: by at most 0.47 % (95th percentile 0.07 %), DDPG's by up to 13.7 % (95th percentile 3.0 %,
#: median 0.02 %): its policy acts near the rudder limit, so one late answer in a turn moves
#: the whole rest of the track. Late steps add up: DDPG -17.0 % with 3 late steps at a
#: real-time factor of 37 (a slower 2-core machine, one core busy), and PD-ILOS +3.28 % in
#: test_interactive.py at 100x with both cores busy.
TRACK_ATOL_L = 1e-9
REALTIME_SPEED_UP = 50.0
# Single-waypoint paths (54 and 96 steps, 11 s of wall time at 50x; the ellipse's 260 steps
# took 29 s): the checks are the same, step for step, on any path.
REALTIME_RUNS = {'ship1': ('/ship1', 'quadrant_1', 'pd'),
                 'ship2': ('/ship2', 'quadrant_2', 'ddpg')}


def _check_realtime_ship(name, bag, summary, ns, scenario, controller) -> None:
    from late_steps import SameLateSteps

    from kcs_experiments.comparison.loading import analyse_run
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from kcs_recording import bag_io
    from kcs_sim import constants as c
    from kcs_common import messages as m

    assert summary['completed'] and summary['mode'] == 'realtime', summary
    data = bag_io.read_run(bag)
    assert set(data.state.controller) <= {controller, 'none'}, set(data.state.controller)
    assert data.state.step.tolist() == list(range(summary['steps'] + 1))
    make = PDILOSController if controller == 'pd' else DDPGController.from_file
    model = SameLateSteps(make(), data.state.rudder_command_rad[1:], c.RUDDER_LIMIT_RAD)
    ref = run_closed_loop(scenario, model)
    late = model.late_steps
    status = data.status[m.STATUS_TOPIC_OF[controller]]
    k_end = int(status.step[np.argmax(status.finished)])
    assert ref.termination == 'finished' and len(ref.x_L) == k_end + 1, (len(ref.x_L), k_end)
    np.testing.assert_allclose(data.state.x_L[:k_end + 1], ref.x_L, atol=TRACK_ATOL_L)
    np.testing.assert_allclose(data.state.y_L[:k_end + 1], ref.y_L, atol=TRACK_ATOL_L)
    run, lockstep = analyse_run(bag), _in_process(scenario, controller)
    rms, rms_ref = run.metrics['rms_cte_L'], lockstep.metrics['rms_cte_L']
    print(f'{name} ({ns}, {scenario}, {controller}) at {REALTIME_SPEED_UP:g}x: '
          f"{len(run.time_s)} steps, real-time factor {summary['real_time_factor']:.1f}, "
          f'late steps {len(late)} (max {max(late, default=0)}), equal to the in-process run '
          f'with those late; RMS {rms:.6f} L; lockstep {rms_ref:.6f} L; difference '
          f'{100 * (rms - rms_ref) / rms_ref:+.3f} %')
    assert run.completed and math.isfinite(rms)
    assert rms == pytest.approx(ref.metrics['rms_cte_L'], rel=1e-9, abs=1e-12)
    if not late:          # the late-step model, with nothing late, is the plain controller
        assert rms == pytest.approx(rms_ref, rel=1e-9, abs=1e-12)


def test_two_namespaced_ships_in_real_time_follow_their_lockstep_runs(ros_node, tmp_path):
    from kcs_interfaces.msg import ShipState
    from rosgraph_msgs.msg import Clock

    from kcs_common import messages as m
    from kcs_common.node_utils import QOS_STREAM

    root_states = roskit.Collector(ros_node, ShipState, m.TOPIC_STATE, QOS_STREAM)
    root_clock = roskit.Collector(ros_node, Clock, m.TOPIC_CLOCK, 10)
    runs = _run_all(REALTIME_RUNS, tmp_path / 'runs',
                    extra=('--mode', 'realtime', '--speed-up', str(REALTIME_SPEED_UP)),
                    executor=ros_node.executor_)
    assert len(root_states) == 0 and len(root_clock) == 0, (len(root_states), len(root_clock))
    for name, (ns, scenario, controller) in REALTIME_RUNS.items():
        _check_realtime_ship(name, *runs[name], ns, scenario, controller)
