"""The late-step model of a real-time run: its in-process twin, read from the recording.

A real-time simulator applies, at each wall tick, the obeyed controller's latest answer. When
the answer to state k comes after the tick that advances state k (a busy machine, or a tick
shorter than the controller's round trip), step k applies the answer to state k - 1 (or an
older one): that step is late. How many steps are late depends on the machine's load, so a
real-time run is not compared with the lockstep run by a tolerance; it is compared exactly
with the in-process run that has the same steps late.

`SameLateSteps` is that in-process run's controller. At each step it computes its own answer,
then applies the one of its recent answers that equals the command the recorded run applied
over the same step (``ShipState.rudder_command_rad`` of the next state). So the recording
says which steps were late and the in-process physics and controller say the rest; the
recorded track must then equal the in-process one to round-off (the tests: 1e-9 L). No
recorded command is read, so an answer the recorder missed, or one to a state before a
reset with the same step number, cannot mislead it.
"""
from __future__ import annotations

from typing import List, Optional, Sequence

import numpy as np

#: An applied command equals an in-process answer to this [rad]. Two successive answers of a
#: turning ship differ by far more; where they are closer (a steady rudder), taking the wrong
#: one moves the track by less than the track check's 1e-9 L.
MATCH_ATOL_RAD = 1e-9
#: How many steps late an applied answer may be (10 steps: 0.56 s of wall time at 100x real
#: time). A run whose rudder was held longer fails the check, as it should.
LAG_MAX = 10
#: Steps that may apply a command no in-process answer gives: the simulator's initial 0, or
#: an answer to a state before a reset, before the first answer of this run arrives.
FREE_START_STEPS = 2


class ScheduleMismatch(AssertionError):
    """A recorded step applied a command that none of the in-process recent answers gives."""


class SameLateSteps:
    """``inner`` (a PD-ILOS or DDPG controller), its answers applied as the recording did.

    ``applied_rad[k]``: the command the recorded run applied over step k (state k -> k + 1)
    [rad, saturated]. Beyond its end every answer is on time. ``lags`` collects, per step, how
    many steps late the applied answer was (None: a command from before the start).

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

    def reset(self, waypoints_L, state_nd) -> None:
        self.answers, self.lags, self.applied = [], [], None
        self.inner.reset(waypoints_L, state_nd)

    def act(self, state_nd, dt_nd: float) -> float:
        """The answer [rad] the recorded run applied at this step (ScheduleMismatch if none)."""
        applied = {'applied_command_rad': self.applied} if self.name == 'pd' else {}
        self.answers.append(float(self.inner.act(state_nd, dt_nd, **applied)))
        k = len(self.answers) - 1
        if k >= len(self.applied_rad):
            lag, self.applied = 0, self.answers[k]
        else:
            lag = self._lag(k)
            self.applied = float(self.applied_rad[k]) if lag is None else self.answers[k - lag]
        self.lags.append(lag)
        return self.applied

    def _lag(self, k: int) -> Optional[int]:
        want = float(self.applied_rad[k])
        lim = self.rudder_limit_rad
        gaps = [abs(float(np.clip(self.answers[k - lag], -lim, lim)) - want)
                for lag in range(min(LAG_MAX, k) + 1)]
        best = int(np.argmin(gaps))          # the first of equal ones: the least late
        if gaps[best] <= MATCH_ATOL_RAD:
            return best
        if k < FREE_START_STEPS:
            return None
        raise ScheduleMismatch(
            f'step {k}: the recorded run applied {want!r} rad, which none of the in-process '
            f'answers to states {k - min(LAG_MAX, k)}..{k} gives (closest off by '
            f'{min(gaps):.3g} rad): a rudder held over {LAG_MAX} steps, or a controller '
            'that answered differently')

    @property
    def late_steps(self) -> List[int]:
        """How late each late step was [steps], in step order."""
        return [lag for lag in self.lags if lag]

    @property
    def finished(self) -> bool:
        return self.inner.finished
