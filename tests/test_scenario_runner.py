"""run_scenario's own logic without a graph: scenarios a controller would refuse, a node's own
error instead of a retry, the simulator's step count, the recording confirmed up to the
simulator's last state (the simulator halted first where the run would sail on)."""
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
    from kcs_bringup.scenario_runner import main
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
    from kcs_bringup import scenario_runner as sr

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
    from kcs_bringup.scenario_runner import node_problems, simulator_steps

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
        self.halts = 0        # halt_simulator calls
        self.halt_accepted = True

    def halt_simulator(self):
        self.halts += 1
        if self.halt_accepted and self.simulator is not None:
            self.simulator = dict(self.simulator, halted=True)
        return self.halt_accepted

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
    from kcs_bringup.scenario_runner import _confirm_recording
    from kcs_sim import messages as m

    dt_ns = 5_480_000_000
    monitor = FakeMonitor(54 * dt_ns, {'step': sim_step, 'stamp_ns': sim_step * dt_ns,
                                       'halted': True, 'controller': 'pd'})
    logged = []
    _confirm_recording(monitor, {'recorder': None, 'simulator': None}, logged.append,
                       halted=True)
    assert monitor.asked == [(m.TOPIC_STATE, sim_step * dt_ns),
                             (m.TOPIC_GUIDANCE, 54 * dt_ns)] and not logged


def test_a_simulator_that_never_says_halted_is_reported_and_the_status_stamp_kept():
    from kcs_bringup.scenario_runner import _confirm_recording
    from kcs_sim import messages as m

    monitor = FakeMonitor(7_000, {'step': 8, 'stamp_ns': 8_000, 'halted': False})
    logged = []
    _confirm_recording(monitor, {'recorder': None, 'simulator': None}, logged.append,
                       halted=True)
    assert monitor.asked == [(m.TOPIC_STATE, 7_000), (m.TOPIC_GUIDANCE, 7_000)]
    assert len(logged) == 1 and 'did not say it halted' in logged[0]
    # A swap run (sailing on at the path end) does not ask the simulator at all.
    monitor = FakeMonitor(7_000, None)
    _confirm_recording(monitor, {'recorder': None, 'simulator': None}, logged.append,
                       halted=False)
    assert monitor.asked == [(m.TOPIC_STATE, 7_000), (m.TOPIC_GUIDANCE, 7_000)]


@pytest.mark.parametrize('reason,swap,halts', [('finished', False, 0), ('finished', True, 1),
                                               ('time_limit', False, 0), ('time_limit', True, 0)])
def test_a_run_that_would_sail_on_is_halted_before_its_last_state_is_confirmed(reason, swap,
                                                                               halts):
    """A finished swap run (at_path_end continue): the runner halts the simulator, then
    waits for its last state in the bag, as for a finished run or one at its time limit
    (max_steps), which halt by themselves and are not asked to."""
    from kcs_bringup.scenario_runner import _end_run
    from kcs_sim import messages as m

    monitor = FakeMonitor(7_000, {'step': 9, 'stamp_ns': 9_000, 'halted': halts == 0})
    logged = []
    _end_run(monitor, {'recorder': None, 'simulator': None}, reason, swap, logged.append)
    assert monitor.halts == halts and not logged
    assert monitor.asked == [(m.TOPIC_STATE, 9_000), (m.TOPIC_GUIDANCE, 7_000)]


def test_a_stalled_run_is_not_halted_and_a_refused_halt_is_reported():
    from kcs_bringup.scenario_runner import _end_run
    from kcs_sim import messages as m

    monitor = FakeMonitor(7_000, {'step': 9, 'stamp_ns': 9_000, 'halted': False})
    logged = []
    _end_run(monitor, {'recorder': None, 'simulator': None}, 'stalled', False, logged.append)
    assert monitor.halts == 0 and not logged
    assert monitor.asked == [(m.TOPIC_STATE, 7_000), (m.TOPIC_GUIDANCE, 7_000)]
    monitor = FakeMonitor(7_000, {'step': 9, 'stamp_ns': 9_000, 'halted': False})
    monitor.halt_accepted = False
    _end_run(monitor, {'recorder': None, 'simulator': None}, 'finished', True, logged.append)
    assert monitor.halts == 1 and len(logged) == 1 and 'did not accept max_steps' in logged[0]
    assert monitor.asked == [(m.TOPIC_STATE, 7_000), (m.TOPIC_GUIDANCE, 7_000)]


class SwapMonitor:
    """A running graph as `_watch` sees it: statuses of step ``step`` (advancing one a spin),
    a simulator that refuses the swap ``refusals`` times (the new controller not heard yet),
    then finishes the path at ``finish_at``."""

    def __init__(self, refusals: int, finish_at: int = 40):
        from kcs_interfaces.msg import GuidanceStatus

        self.controller, self.refusals, self.finish_at = 'pd', refusals, finish_at
        self.asked, self.count, self.finished = [], 0, False
        self.last_status = GuidanceStatus(step=0)

    def missing_nodes(self, names):
        return []

    def spin_for(self, seconds):
        self.count += 1
        self.last_status.step = self.count
        self.finished = self.count >= self.finish_at

    def sim_time_s(self):
        return 5.0 * self.last_status.step

    def resume_simulator(self, max_steps):
        self.resumed = (self.last_status.step, max_steps)
        return True

    def set_controller(self, name):
        self.asked.append(self.last_status.step)
        if len(self.asked) <= self.refusals:
            return False, "no controller publishes under 'ddpg' (sources heard: 'pd')"
        self.controller = name
        return True, ''


class LiveProcess:
    def alive(self):
        return True


def test_a_refused_swap_is_asked_again_and_one_refused_too_long_names_the_reason(monkeypatch):
    import kcs_bringup.scenario_runner as runner

    from types import SimpleNamespace

    # The runner's clock only: 1 s a call.
    monkeypatch.setattr(runner, 'time', SimpleNamespace(monotonic=iter(range(10**6)).__next__))
    monitor = SwapMonitor(refusals=2)
    reason, record = runner._watch(monitor, {'simulator': LiveProcess()}, 1000, 1e9,
                                   runner._Swap(50.0, 'pd', 'ddpg'), lambda *a: None)
    assert reason == 'finished' and record['to'] == 'ddpg' and monitor.controller == 'ddpg'
    assert record['requested_at_time_s'] == 50.0 and record['at_time_s'] >= 50.0, record
    assert len(monitor.asked) == 3 and monitor.asked[0] == 10   # from t = 50 s: step 10 on
    # Still refused after SWAP_TIMEOUT_S: the run ends with the simulator's reason.
    monitor = SwapMonitor(refusals=10**6, finish_at=10**6)
    with pytest.raises(RuntimeError, match=r"could not swap the controller to 'ddpg' in 30 s: "
                                           r'no controller publishes'):
        runner._watch(monitor, {'simulator': LiveProcess()}, 10**6, 1e9,
                      runner._Swap(50.0, 'pd', 'ddpg'), lambda *a: None)
    assert runner.SWAP_TIMEOUT_S == 30.0 and 5 < len(monitor.asked) < 40


@pytest.mark.parametrize('swap_at_s,not_done', [
    (50.0, "refused by the simulator: no controller publishes under 'ddpg'"),
    (10**6, 'the run ended before the swap time')])
def test_a_swap_the_run_ended_before_is_reported_as_not_done(monkeypatch, swap_at_s, not_done):
    """A lockstep ship can finish before a new controller is heard (seen: 4 of 5 lockstep runs
    swapping to DDPG at step 20 of quadrant_1): the record says so, with the reason."""
    from types import SimpleNamespace

    import kcs_bringup.scenario_runner as runner

    monkeypatch.setattr(runner, 'time', SimpleNamespace(monotonic=iter(range(10**6)).__next__))
    monitor = SwapMonitor(refusals=10**6, finish_at=20)
    reason, record = runner._watch(monitor, {'simulator': LiveProcess()}, 1000, 1e9,
                                   runner._Swap(swap_at_s, 'pd', 'ddpg'), lambda *a: None)
    assert reason == 'finished' and monitor.controller == 'pd'
    assert record['not_done'].startswith(not_done), record
    assert (record['requested_at_time_s'], record['from'], record['to']) == (swap_at_s, 'pd',
                                                                             'ddpg')
    # Without a swap asked for, there is no record at all.
    assert runner._watch(SwapMonitor(0, finish_at=3), {}, 1000, 1e9, None, print) == \
        ('finished', None)


def test_a_lockstep_swap_is_made_at_its_step_and_the_simulator_run_on():
    """Lockstep: the simulator halts at the swap's step (max_steps); the swap is made once that
    step's status is in, then the simulator runs on up to the time limit's step."""
    import kcs_bringup.scenario_runner as runner

    monitor = SwapMonitor(refusals=0)
    reason, record = runner._watch(monitor, {}, 1000, 1e9,
                                   runner._Swap(50.0, 'pd', 'ddpg', at_step=12,
                                                resume_max_steps=1000), lambda *a: None)
    assert reason == 'finished' and record['to'] == 'ddpg'
    assert monitor.asked == [12] and monitor.resumed == (12, 1000)
