"""run_scenario's own logic without a graph: scenarios a controller would refuse, a node's own
error instead of a retry, the simulator's step count, the recording confirmed up to the
simulator's last state (where the simulator halted: at the path end or its time limit)."""
from __future__ import annotations

import pytest

SHORT = """name: short_leg
path:
  waypoints_L: [[10.0, 0.0], [10.8, 0.0], [20.0, 0.0]]
start: {x_L: 0.0, y_L: 0.0, psi_deg: 0.0, u_nd: 1.0}
"""


class FakeProcess:
    def __init__(self, text: str):
        self.text = text

    def output(self) -> str:
        return self.text


@pytest.mark.parametrize('controller', ['pd', 'ddpg'])
def test_a_path_the_controller_would_refuse_is_refused_before_any_node_starts(
        tmp_path, capsys, controller):
    from kcs_experiments.scenario_runner import main
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSConfig
    from kcs_guidance.waypoints import WaypointManager

    radius_L = (PDILOSConfig().switch_radius_L if controller == 'pd'
                else DDPGController.from_file().switch_radius_L)

    src = tmp_path / 'short_leg.yaml'
    src.write_text(SHORT)
    with pytest.raises(ValueError) as node_says:   # what the controller node would say
        WaypointManager(radius_L, 0.5).reset([[10.0, 0.0], [10.8, 0.0], [20.0, 0.0]],
                                             (0.0, 0.0))
    out = tmp_path / 'run'
    assert main(['--scenario', str(src), '--controller', controller, '--out', str(out),
                 '--attempts', '1']) == 2
    err = capsys.readouterr().err
    assert str(node_says.value) in err and str(src) in err and 'would refuse' in err
    assert not out.exists()


def test_a_stuck_graph_whose_node_said_why_is_reported_not_retried(monkeypatch, tmp_path):
    from kcs_experiments import scenario_runner as sr

    calls = []

    def stuck(*args, **kwargs):
        calls.append(1)
        return {'end_reason': 'stalled', 'steps': 0,
                'node_problems': ["ilos: [WARN] refused path 'x': segment 2 is 0.8 L long"]}
    monkeypatch.setattr(sr, 'run_once', stuck)
    with pytest.raises(RuntimeError, match=r"the nodes said:\n  ilos: .*refused path 'x'"):
        sr.run_scenario('quadrant_1', 'pd', tmp_path / 'r', attempts=3, log=lambda s: None)
    assert len(calls) == 1


def test_node_problems_and_the_simulators_step_count_come_from_the_logs():
    from kcs_experiments.scenario_runner import node_problems, simulator_steps

    procs = {'ilos': FakeProcess("[INFO] up\n[WARN] [ilos]: refused path 'p': " + 'x' * 5000),
             'agent': FakeProcess('[ERROR] [agent]: boom\n[INFO] fine\n'),
             'path': FakeProcess('[INFO] published\n')}
    found = node_problems(procs)
    assert [f.split(':', 1)[0] for f in found] == ['ilos', 'agent']
    assert all(len(f) < 400 for f in found)
    sim = FakeProcess('[INFO] up\n[INFO] [simulator]: simulator stopped at step 41 '
                      '(states 0..41 published)\n')
    assert simulator_steps(sim) == 41
    assert simulator_steps(FakeProcess('[INFO] up\n')) is None


class FakeMonitor:
    """The runner's view of a graph whose controller said finished at the status stamp and
    whose simulator answers ~/status with ``simulator`` (None: no answer)."""

    def __init__(self, status_ns: int, simulator):
        from builtin_interfaces.msg import Time
        from kcs_interfaces.msg import GuidanceStatus

        self.controller = 'pd'
        self.last_status = GuidanceStatus(finished=True)
        self.last_status.header.stamp = Time(sec=status_ns // 10**9, nanosec=status_ns % 10**9)
        self.simulator = simulator
        self.asked = []       # (topic, stamp_ns) the recorder was asked to hold

    def steering_at(self, step):
        return self.controller

    def wait_status(self, node, predicate, timeout_s=10.0):
        assert node == 'simulator'
        return self.simulator if self.simulator is not None and predicate(self.simulator) \
            else None

    def recorder_has(self, topic, stamp_ns, timeout_s=10.0):
        self.asked.append((topic, stamp_ns))
        return True


@pytest.mark.parametrize('sim_step', [54, 55])
def test_the_recording_is_confirmed_up_to_the_simulators_last_state(sim_step):
    """The simulator may step once more before the finished status (step 54) reaches it: the
    runner must wait for that state in the bag, not for the status's (CI lost state 55)."""
    from kcs_experiments.scenario_runner import _confirm_recording
    from kcs_common import messages as m

    dt_ns = 5_480_000_000
    monitor = FakeMonitor(54 * dt_ns, {'step': sim_step, 'stamp_ns': sim_step * dt_ns,
                                       'halted': True, 'controller': 'pd'})
    logged = []
    _confirm_recording(monitor, {'recorder': None, 'simulator': None}, logged.append,
                       halted=True)
    assert monitor.asked == [(m.TOPIC_STATE, sim_step * dt_ns),
                             (m.TOPIC_GUIDANCE, 54 * dt_ns)] and not logged


def test_a_simulator_that_never_says_halted_is_reported_and_the_status_stamp_kept():
    from kcs_experiments.scenario_runner import _confirm_recording
    from kcs_common import messages as m

    monitor = FakeMonitor(7_000, {'step': 8, 'stamp_ns': 8_000, 'halted': False})
    logged = []
    _confirm_recording(monitor, {'recorder': None, 'simulator': None}, logged.append,
                       halted=True)
    assert monitor.asked == [(m.TOPIC_STATE, 7_000), (m.TOPIC_GUIDANCE, 7_000)]
    assert len(logged) == 1 and 'did not say it halted' in logged[0]
    # A run not halted (a stalled graph) does not ask the simulator at all.
    monitor = FakeMonitor(7_000, None)
    _confirm_recording(monitor, {'recorder': None, 'simulator': None}, logged.append,
                       halted=False)
    assert monitor.asked == [(m.TOPIC_STATE, 7_000), (m.TOPIC_GUIDANCE, 7_000)]


@pytest.mark.parametrize('reason,asks', [('finished', True), ('time_limit', True),
                                         ('stalled', False)])
def test_a_halted_run_waits_for_the_simulators_last_state_and_a_stalled_one_does_not(reason,
                                                                                   asks):
    """A finished run or one at its time limit halts by itself (a swap run too): the runner
    waits for the simulator's last state in the bag; a stalled graph is not asked."""
    from kcs_experiments.scenario_runner import _end_run
    from kcs_common import messages as m

    monitor = FakeMonitor(7_000, {'step': 9, 'stamp_ns': 9_000, 'halted': True})
    logged = []
    _end_run(monitor, {'recorder': None, 'simulator': None}, reason, logged.append)
    assert not logged
    assert monitor.asked == [(m.TOPIC_STATE, 9_000 if asks else 7_000),
                             (m.TOPIC_GUIDANCE, 7_000)]


def test_a_swap_run_has_the_simulator_swap_itself_at_the_step():
    """Both controllers run and answer state 0 first; the simulator obeys the new one from the
    swap's step (swap_to, swap_at_step), and holds at the path end that the controller
    steering the step says (no finished_topic: the simulator's default, hold)."""
    from pathlib import Path

    from kcs_experiments.scenario_runner import first_step_at, graph_nodes
    from kcs_guidance.paths import load_scenario
    from kcs_sim.simulator_node import STEP_PERIOD_S

    at = first_step_at(700.0, 'swap time')
    assert (at - 1) * STEP_PERIOD_S < 700.0 <= at * STEP_PERIOD_S
    nodes = {exe: params for _, exe, params in graph_nodes(
        load_scenario('ellipse_calm'), 'pd', Path('/tmp/x'), swap=('ddpg', at))}
    assert {'pd_controller', 'ilos', 'agent'} <= set(nodes)
    sim = nodes['simulator']
    assert (sim['swap_to'], sim['swap_at_step'], sim['controller']) == ('ddpg', at, 'pd')
    assert sim['wait_for_sources'] == 'pd,ddpg'
    assert 'at_path_end' not in sim and 'finished_topic' not in sim, sim
    plain = {exe: params for _, exe, params in graph_nodes(
        load_scenario('ellipse_calm'), 'pd', Path('/tmp/x'))}
    assert 'swap_to' not in plain['simulator'] and 'agent' not in plain


@pytest.mark.ros
def test_the_monitor_follows_the_controller_that_steers_each_step():
    """From the swap's step on, the old controller's statuses (it answers every state) are not
    the run's: a 'finished' of PD-ILOS after the swap must not end a run that DDPG steers."""
    from kcs_experiments.scenario_runner import Monitor
    from kcs_interfaces.msg import GuidanceStatus

    monitor = Monitor('pd', swap=('ddpg', 10))
    try:
        assert [monitor.steering_at(k) for k in (0, 9, 10, 11)] == ['pd', 'pd', 'ddpg', 'ddpg']
        monitor._on_status('pd', GuidanceStatus(step=9))
        monitor._on_status('ddpg', GuidanceStatus(step=9))
        assert monitor.count == 1 and monitor.last_status.step == 9
        monitor._on_status('pd', GuidanceStatus(step=12, finished=True))
        assert not monitor.finished and monitor.count == 1
        monitor._on_status('ddpg', GuidanceStatus(step=12))
        monitor._on_status('ddpg', GuidanceStatus(step=13, finished=True))
        assert monitor.finished and monitor.count == 3 and monitor.last_status.step == 13
    finally:
        monitor.close()


@pytest.mark.parametrize('steps,shown,not_done', [
    (30, True, None), (20, False, "the run ended at step 20, before the swap's step 20"),
    (12, False, "the run ended at step 12, before the swap's step 20"),
    (30, False, "the recording shows no swap (the simulator's log says why)")])
def test_a_swap_the_recording_does_not_show_is_reported_as_not_done(monkeypatch, steps, shown,
                                                                    not_done):
    """The planned swap is settled from the recording: shown, it is the run's swap; not shown
    (the run ended at or before the swap's step, or the simulator did not make it), the
    summary says so (swap_not_done, with the reason, and a warning) and the run is the old
    controller's."""
    import kcs_experiments.scenario_runner as runner
    from kcs_sim.simulator_node import STEP_PERIOD_S

    plan = {'at_time_s': 20 * STEP_PERIOD_S, 'at_step': 20, 'from': 'pd', 'to': 'ddpg',
            'requested_at_time_s': 110.0}
    monkeypatch.setattr(runner, 'recorded_swap',
                        lambda bag, requested, log: dict(requested) if shown else None)
    summary, said = {'steps': steps, 'controller': 'pd', 'swap': dict(plan)}, []
    runner._settle_swap(summary, None, said.append)
    if not_done is None:
        assert summary['swap'] == plan and summary['controller'] == 'pd->ddpg' and not said
    else:
        assert 'swap' not in summary and summary['controller'] == 'pd'
        assert summary['swap_not_done'] == {
            'requested_at_time_s': 110.0, 'at_step': 20, 'from': 'pd', 'to': 'ddpg',
            'not_done': not_done}
        assert len(said) == 1 and 'was not made' in said[0]


def test_the_agent_model_is_a_shipped_name_or_a_file_as_the_agent_node_takes_it():
    from kcs_drl_agent.controller import resolve_policy
    from kcs_experiments.scenario_runner import check_scenario_for
    from kcs_guidance.paths import load_scenario
    sc = load_scenario("ellipse_calm")
    for model in ("preview", "groups/sac_preview_s0", str(resolve_policy("sac_paper")), None):
        check_scenario_for(sc, ["ddpg"], model)                     # loads, no error
    with pytest.raises(ValueError, match="cannot load the agent policy.*no_such_policy"):
        check_scenario_for(sc, ["ddpg"], "no_such_policy")
