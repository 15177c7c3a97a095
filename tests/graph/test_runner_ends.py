"""`run_scenario` runs that end other than at a plain path end, through the graph.

A swap run (real time, PD-ILOS -> DDPG part way): the simulator holds at the path end that
DDPG, steering from the swap on, says (before, it sailed on until the runner halted it), and
the runner waits for its last state in the bag. A time-limited run (lockstep): the simulator
halts at the limit's step itself (`max_steps` set at its start). Each bag must hold every state
0..steps, one per step, where the simulator's own count says; before, these runs were stopped
with the simulator running, and a state not yet delivered could be lost. The swap run's record must show the swap (PD before, DDPG
after); the time-limited run must end at its limit, not hundreds of steps past it.
"""
from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

SWAP_SCENARIO = 'quadrant_1'      # about 55 steps under PD-ILOS
SWAP_SPEED_UP = 50.0              # 0.11 s of wall time a step: about 6 s for the path
#: Long enough (hundreds of steps) that the lockstep run cannot finish before the runner,
#: which looks at the time every 50 ms, sees the limit.
LIMIT_SCENARIO = 'ellipse_calm'


def _run(tmp_path: Path, monkeypatch, name: str, scenario: str, **kwargs):
    from kcs_experiments.scenario_runner import run_scenario
    from kcs_recording import bag_io

    monkeypatch.setenv('KCS_LOG_DIR', str(tmp_path / 'logs'))
    said = []
    summary = run_scenario(scenario, 'pd', tmp_path / name, attempts=1, log=said.append,
                           **kwargs)
    logs = sorted((tmp_path / 'logs' / name).glob('simulator-*.log'))
    assert logs, list((tmp_path / 'logs').rglob('*'))
    sim_log = logs[-1].read_text(errors='replace')
    assert not [s for s in said if 'warning' in s], said
    run = bag_io.read_run(tmp_path / name)
    # Every state the simulator counted is in the bag, one per step.
    n = summary['steps'] + 1
    assert run.state.step.tolist() == list(range(n)), (len(run.state), n, summary)
    return summary, run, sim_log


def _step_s() -> float:
    """The simulator's step, the paper's 0.3 L/U [s]."""
    from kcs_sim.simulator_node import STEP_PERIOD_S
    return STEP_PERIOD_S


def test_a_swap_run_holds_at_the_path_end_and_its_bag_holds_every_state(tmp_path, monkeypatch):
    """In real time (as the demo's swap run), PD-ILOS -> DDPG at step 20 of about 55."""
    summary, run, sim_log = _run(tmp_path, monkeypatch, 'swap', SWAP_SCENARIO, mode='realtime',
                                 speed_up=SWAP_SPEED_UP, swap_at_s=20 * _step_s(),
                                 swap_to='ddpg')
    assert summary['completed'] and summary['end_reason'] == 'finished', summary
    # The simulator swaps itself at the step: exactly there in real time too (a swap made when
    # the runner saw the time landed 0-2 steps late at 200x).
    assert summary['controller'] == 'pd->ddpg' and summary['swap']['at_step'] == 20, summary
    # What was asked for stays the request (not the time the runner made it).
    assert summary['swap']['requested_at_time_s'] == 20 * _step_s(), summary
    # It ends itself at the path end DDPG says (at_path_end hold), not halted by the runner.
    assert 'path finished at step' in sim_log and 'at_path_end=hold' in sim_log \
        and 'set at step' not in sim_log, sim_log[-2000:]
    at = summary['swap']['at_step']
    # State k + 1 names the source of the command applied at step k (compare.controller_swaps).
    steering = [str(name) for name in run.state.controller[1:]]
    assert set(steering[:at]) == {'pd'} and set(steering[at:]) == {'ddpg'}, (at, steering)
    print(f"\nswap requested at step 20, applied at step {at}; halted at step "
          f"{summary['steps']}, {len(run.state)} states recorded")


class SwapAt:
    """In-process twin of a lockstep swap run: both controllers act on every state (as their
    nodes answer every state); the commands of steps 0..at_step-1 are ``first``'s, then
    ``second``'s; finished is the steering one's."""

    name = 'pd->ddpg'

    def __init__(self, first, second, at_step: int):
        self.first, self.second, self.at_step, self.k = first, second, at_step, 0

    def reset(self, waypoints_L, state_nd):
        self.first.reset(waypoints_L, state_nd.copy())
        self.second.reset(waypoints_L, state_nd.copy())
        self.k = 0

    def act(self, state_nd, dt_nd):
        a, b = self.first.act(state_nd.copy(), dt_nd), self.second.act(state_nd.copy(), dt_nd)
        self.k += 1
        return a if self.k <= self.at_step else b

    @property
    def finished(self):
        return (self.second if self.k > self.at_step else self.first).finished


def test_a_lockstep_swap_lands_at_its_step_and_equals_the_in_process_run(tmp_path, monkeypatch):
    """Lockstep: the simulator swaps itself at the swap's step (swap_to, swap_at_step); every
    controller answered state 0 first (wait_for_sources). The bag equals, to 1e-9 L, the
    in-process run that switches from PD-ILOS to DDPG at that step, and it ends where DDPG says
    the path is finished."""
    import numpy as np

    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from kcs_common import messages as m

    at = 20
    summary, run, sim_log = _run(tmp_path, monkeypatch, 'swap_lockstep', SWAP_SCENARIO,
                                 swap_at_s=at * _step_s(), swap_to='ddpg')
    assert summary['completed'] and summary['swap']['at_step'] == at, summary
    assert summary['swap']['requested_at_time_s'] == at * _step_s(), summary
    assert f"now obeying controller 'ddpg' (from step {at})" in sim_log, sim_log[-3000:]
    steering = [str(name) for name in run.state.controller[1:]]
    assert set(steering[:at]) == {'pd'} and set(steering[at:]) == {'ddpg'}, steering
    ref = run_closed_loop(SWAP_SCENARIO, SwapAt(PDILOSController(), DDPGController.from_file(),
                                                at))
    assert ref.termination == 'finished'
    status = run.status[m.TOPIC_AGENT_STATUS]
    k_end = int(status.step[np.argmax(status.finished)])
    assert status.finished.any() and len(ref.x_L) == k_end + 1 <= len(run.state), \
        (len(ref.x_L), k_end, len(run.state))
    np.testing.assert_allclose(run.state.x_L[:k_end + 1], ref.x_L, atol=1e-9)
    np.testing.assert_allclose(run.state.y_L[:k_end + 1], ref.y_L, atol=1e-9)
    # It held by itself where DDPG said finished (before, the lockstep ship sailed on until the
    # runner halted it; now nothing else halts it, and _run requires no warning, such as the
    # simulator's not saying it halted). It may have taken a step or more before that status
    # reached it (two, once, in a whole make test with one core kept busy): the bag equals
    # the twin up to k_end above.
    assert f'path finished at step {k_end}' in sim_log and 'at_path_end=hold' in sim_log, \
        (k_end, summary['steps'], sim_log[-2000:])
    gap = max(np.abs(run.state.x_L[:k_end + 1] - ref.x_L).max(),
              np.abs(run.state.y_L[:k_end + 1] - ref.y_L).max())
    print(f'\nlockstep swap at step {at}: DDPG finished at step {k_end} (held at step '
          f"{summary['steps']}), "
          f'max |bag - in-process| = {gap:.3g} L')


def test_a_time_limited_run_halts_at_its_limit_and_its_bag_holds_every_state(tmp_path,
                                                                              monkeypatch):
    """The limit is the simulator's max_steps: it halts at the first step at or past it,
    exactly (watched on the clock, the limit of 15 steps was passed by 225 in lockstep)."""
    from kcs_experiments.scenario_runner import first_step_at

    limit_s = 15 * _step_s()
    assert first_step_at(limit_s) == 15 and first_step_at(limit_s + 1.0) == 16
    summary, run, sim_log = _run(tmp_path, monkeypatch, 'limited', LIMIT_SCENARIO,
                                 time_limit_s=limit_s)
    assert not summary['completed'] and summary['end_reason'] == 'time_limit', summary
    assert summary['steps'] == 15 and 'max_steps=15 reached' in sim_log, \
        (summary, sim_log[-2000:])
    # Times travel as stamps, whole nanoseconds.
    assert run.state.time_s[-1] == pytest.approx(limit_s, abs=1e-9)
    assert summary['sim_time_s'] == pytest.approx(limit_s, abs=1e-9)


@pytest.mark.parametrize('bad', [0.0, -5.0, float('nan'), float('inf')])
def test_a_bad_time_limit_is_refused_before_anything_starts(tmp_path, capsys, bad):
    from kcs_experiments.scenario_runner import main

    out = tmp_path / 'run'
    assert main(['--scenario', 'quadrant_1', '--out', str(out), '--time-limit-s', str(bad)]) == 2
    err = capsys.readouterr().err
    assert 'time limit must be a positive number of seconds' in err and 'Traceback' not in err
    assert not out.exists() and not (tmp_path / 'logs').exists()
