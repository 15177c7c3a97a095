"""The late-step model of a real-time run: its in-process twin, read from the recording.

A real-time simulator applies, at each wall tick, the obeyed controller's latest answer. When
the answer to state k comes after the tick that advances state k (a busy machine, or a tick
shorter than the controller's round trip), step k applies the answer to state k - 1 (or an
older one): that step is late. How many steps are late depends on the machine's load, so a
real-time run is not compared with the lockstep run by a tolerance; it is compared exactly
with the in-process run that has the same steps late.

`SameLateSteps` is that in-process run's controller. At each step it computes its own answer
and applies the command the recorded run applied over the same step (``ShipState.
rudder_command_rad`` of the next state), after checking that it is one of its own answers
that the simulator could have applied there. So the recording says which steps were late,
the in-process controller must have given every command applied, and the in-process physics,
driven by those commands, must give the recorded track to round-off (the tests: 1e-9 L). No
recorded command message is read, so an answer the recorder missed, or one to a state before
a reset with the same step number, cannot mislead it.
"""
from __future__ import annotations

from typing import List, Optional, Sequence

import numpy as np

#: An applied command equals an in-process answer to this [rad]: the graph's answers and the
#: in-process ones part by round-off only (seen: 1e-16 in short runs; 2e-9 after 440 steps of a
#: run gone astray, whose track amplifies it), while successive answers of a turning ship
#: differ by 1e-3 and more. Which of two answers closer than this was applied does not matter:
#: the physics is driven by the recorded command itself.
MATCH_ATOL_RAD = 1e-7
#: Steps that may apply a command no in-process answer gives: the simulator's initial 0, or
#: an answer to a state before a reset, before the first answer of this run arrives.
FREE_START_STEPS = 2


class ScheduleMismatch(AssertionError):
    """A recorded step applied a command that none of the in-process answers it could have
    applied gives."""


class SameLateSteps:
    """``inner`` (a PD-ILOS or DDPG controller), its answers applied as the recording did.

    ``applied_rad[k]``: the command the recorded run applied over step k (state k -> k + 1)
    [rad, saturated]; it is what the in-process physics is given. Beyond its end every
    answer is on time.

    Which answer step k applied: the simulator applies the latest command it received, and a
    controller answers its states in order, so step k applies the answer to a state j with
    j <= k and j no older than the one step k - 1 applied; there is no bound on how late (at
    2000x real time, with both cores busy, answers came up to 40 steps late). Of the
    answers in that range that give the recorded command, the oldest is taken as applied
    (where a saturated rudder makes several equal, the oldest keeps every later answer in
    range); ``lags`` reports, per step, how late the newest of them is (0: on time; None: a
    command from before the start).

    PD-ILOS is given the previous *applied* command (``applied_command_rad``), whose
    saturation its anti-windup reads as the ILOS node reads it from the state it answers
    (``ShipState.rudder_command_rad``); in process the controller would otherwise look at its
    own latest answer, which differs after a late step.
    """

    def __init__(self, inner, applied_rad: Sequence[float], rudder_limit_rad: float):
        self.inner, self.name = inner, inner.name
        self.applied_rad = np.asarray(applied_rad, dtype=float)
        self.rudder_limit_rad = float(rudder_limit_rad)
        self.answers: List[float] = []
        self.lags: List[Optional[int]] = []
        self.applied: Optional[float] = None
        self._oldest = 0                     # no step may apply an answer older than this

    def reset(self, waypoints_L, state_nd) -> None:
        self.answers, self.lags, self.applied, self._oldest = [], [], None, 0
        self.inner.reset(waypoints_L, state_nd)

    def act(self, state_nd, dt_nd: float) -> float:
        """The answer [rad] the recorded run applied at this step (ScheduleMismatch if none)."""
        applied = {'applied_command_rad': self.applied} if self.name == 'pd' else {}
        self.answers.append(float(self.inner.act(state_nd, dt_nd, **applied)))
        k = len(self.answers) - 1
        if k >= len(self.applied_rad):
            self.lags.append(0)
            self.applied = self.answers[k]
            return self.applied
        matches = self._matches(k)
        if matches:
            self._oldest = matches[0]
        self.lags.append(k - matches[-1] if matches else None)
        self.applied = float(self.applied_rad[k])
        return self.applied

    def _matches(self, k: int) -> List[int]:
        """The states j in [oldest, k] whose answer gives step k's recorded command."""
        want, lim = float(self.applied_rad[k]), self.rudder_limit_rad
        gaps = [abs(float(np.clip(self.answers[j], -lim, lim)) - want)
                for j in range(self._oldest, k + 1)]
        matches = [self._oldest + i for i, gap in enumerate(gaps) if gap <= MATCH_ATOL_RAD]
        if matches or k < FREE_START_STEPS:
            return matches
        raise ScheduleMismatch(
            f'step {k}: the recorded run applied {want!r} rad, which none of the in-process '
            f'answers to states {self._oldest}..{k} gives (closest off by {min(gaps):.3g} rad; '
            f'an older one cannot follow the answer to state {self._oldest}, applied before): '
            'a controller that answered differently, or a command from elsewhere')

    @property
    def late_steps(self) -> List[int]:
        """How late each late step was [steps], in step order."""
        return [lag for lag in self.lags if lag]

    @property
    def finished(self) -> bool:
        return self.inner.finished
