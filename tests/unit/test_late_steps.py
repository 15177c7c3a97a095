"""The late-step model of the real-time tests (tests/late_steps.py), in process, no graph.

A run made with known steps late stands in for a recording: its applied commands alone must
give back those late steps and the same track, bit for bit; a command no answer gives fails
with the step named, and so does one older than the answer applied at the step before (the
simulator applies the latest command it received).
"""
from __future__ import annotations

import numpy as np
import pytest

from late_steps import SameLateSteps, ScheduleMismatch

SCENARIO = 'ellipse_calm'
#: step: how many steps late its answer is. As in the simulator, which applies the latest
#: answer it received, no step applies an older answer than the step before (21 and 150 hold).
LATE = {20: 1, 21: 2, 90: 1, 148: 1, 149: 2, 150: 3}


class _LateAt:
    """PD-ILOS with the answers at LATE's steps taken from that many states back."""

    def __init__(self, inner, late: dict):
        self.inner, self.name, self.late = inner, inner.name, late
        self.answers, self.applied = [], None

    def reset(self, waypoints_L, state_nd) -> None:
        self.answers, self.applied = [], None
        self.inner.reset(waypoints_L, state_nd)

    def act(self, state_nd, dt_nd: float) -> float:
        self.answers.append(self.inner.act(state_nd, dt_nd, applied_command_rad=self.applied))
        k = len(self.answers) - 1
        self.applied = self.answers[k - self.late.get(k, 0)]
        return self.applied

    @property
    def finished(self) -> bool:
        return self.inner.finished


@pytest.fixture(scope='module')
def late_run():
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c

    run = run_closed_loop(SCENARIO, _LateAt(PDILOSController(), LATE))
    assert run.termination == 'finished'
    return run, np.clip(run.rudder_cmd_rad, -c.RUDDER_LIMIT_RAD, c.RUDDER_LIMIT_RAD)


def test_the_applied_commands_give_back_the_late_steps_and_the_track(late_run):
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c

    run, applied_rad = late_run
    model = SameLateSteps(PDILOSController(), applied_rad, c.RUDDER_LIMIT_RAD)
    again = run_closed_loop(SCENARIO, model)
    assert {k: lag for k, lag in enumerate(model.lags) if lag} == LATE
    assert model.late_steps == [LATE[k] for k in sorted(LATE)]
    np.testing.assert_array_equal(again.states_nd, run.states_nd)
    # The on-time run differs: the late steps are what the model reproduces.
    on_time = run_closed_loop(SCENARIO, PDILOSController())
    n = min(len(on_time.x_L), len(run.x_L))
    assert np.abs(on_time.x_L[:n] - run.x_L[:n]).max() > 1e-6


def test_a_command_no_answer_gives_is_named_with_its_step(late_run):
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c

    _, applied_rad = late_run
    bad = applied_rad.copy()
    bad[60] += 1e-3                                   # a command held from nowhere
    with pytest.raises(ScheduleMismatch, match=r'^step 60: the recorded run applied'):
        run_closed_loop(SCENARIO, SameLateSteps(PDILOSController(), bad, c.RUDDER_LIMIT_RAD))


def test_an_answer_older_than_one_applied_before_is_refused(late_run):
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c

    _, applied_rad = late_run
    bad = applied_rad.copy()
    bad[60] = applied_rad[40]                         # step 59 applied the answer to state 59
    with pytest.raises(ScheduleMismatch, match=r'^step 60: .* states 59\.\.60 gives'):
        run_closed_loop(SCENARIO, SameLateSteps(PDILOSController(), bad, c.RUDDER_LIMIT_RAD))
