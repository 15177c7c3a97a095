"""The simulator's logic without ROS: command arbitration, lockstep bookkeeping, timeouts.

The node (:mod:`kcs_sim.simulator_node`) only turns messages, parameters and timers into calls
of :class:`SimulatorCore`. Everything that decides what the ship does lives here so that it is
unit-tested on its own and shared with the in-process runs:

- commands from several controllers may arrive; only the source named `controller` is obeyed;
- a non-finite command is rejected and counted (never reaches the model); a command beyond
  +-35 deg is saturated;
- in lockstep, state k is advanced only when the active controller answered state k, or when
  the node declares a timeout (a counted miss, then 'hold' the last command or go 'amidships');
- the model is stepped with :func:`kcs_sim.model.step_nd` (the one implementation).

Units: the core keeps the prime-II state of :mod:`kcs_sim.model` (NED, lengths in L); the
wind is given in SI (m/s, direction it comes FROM) and converted here. A sea state
(:meth:`SimulatorCore.set_sea`: wind load model, gusts, current, propeller revolutions) takes
precedence over the plain wind of :meth:`SimulatorCore.set_wind`; its gusts and tide are
evaluated at the core's own step times by :class:`kcs_sim.sea.SeaSampler`, as in-process.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Optional

import numpy as np

from kcs_sim import constants as c
from kcs_common.angles import sat
from kcs_sim.faults import FaultStage
from kcs_sim.model import ModelDomainError, initial_state, step_nd, wind_from_to_rad
from kcs_sim.sea import SeaSampler, SeaState

TIMEOUT_POLICIES = ('hold', 'amidships')


@dataclass
class CommandVerdict:
    """What happened to one submitted command."""

    accepted: bool              # stored as the latest command of its source
    answers_pending: bool       # it is the active controller's answer to the pending step
    saturated: bool = False
    reason: str = ''


@dataclass
class StepRecord:
    """The command that was applied in a step, and why."""

    rudder_command_rad: float
    source: str                 # the source obeyed, or 'hold' / 'amidships' on a timeout
    timed_out: bool


class Steering:
    """Which controller steers each step of a run (its answer to state k is applied at step
    k): the last one set at or before that step. The simulator keeps one of its run's swaps;
    run_scenario's monitor one of the swap it planned."""

    def __init__(self, controller: str) -> None:
        self._changes = [(0, controller)]   # (first step, controller), in order of change

    def set(self, step: int, controller: str) -> None:
        """``controller`` steers from ``step`` on (set twice at one step: the last counts)."""
        self._changes.append((int(step), controller))

    def at(self, step: int) -> str:
        """The controller that steers ``step``."""
        steering = self._changes[0][1]
        for first_step, name in self._changes:
            if first_step <= step:
                steering = name
        return steering


@dataclass
class SimulatorCore:
    """One ship, its clock and its command bookkeeping.

    ``dt_nd`` is the step (publish) period and ``substeps`` the RK4 sub-steps per step.
    """

    dt_nd: float = 0.3
    substeps: int = 3
    controller: str = 'pd'
    on_timeout: str = 'hold'
    rudder_limit_rad: float = c.RUDDER_LIMIT_RAD
    state_nd: np.ndarray = field(default_factory=initial_state)
    step_index: int = 0
    time_nd: float = 0.0
    rejected_commands: int = 0
    command_timeouts: int = 0
    wind_speed_mps: float = 0.0
    wind_from_rad: float = 0.0
    wind_enabled: bool = True
    current_speed_mps: float = 0.0
    current_to_rad: float = 0.0
    sea: Optional[SeaSampler] = None
    #: commands pass through this stage (latency, drops, a frozen controller; kcs_sim.faults)
    faults: Optional[FaultStage] = None
    #: on_timeout 'hold': hold at most this many consecutive misses, then amidships (0: no limit)
    hold_limit_steps: int = 0
    _misses_in_row: int = 0
    last_applied: StepRecord = field(
        default_factory=lambda: StepRecord(0.0, 'none', False))
    _latest: Dict[str, tuple] = field(default_factory=dict)   # source -> (rudder_rad, step)
    sources_seen: set = field(default_factory=set)   # every command source since start
    _answered: Optional[float] = None                          # active answer to step_index
    _ever_answered: bool = False
    _steering: Optional[Steering] = None   # the controller of each step of this run

    def __post_init__(self) -> None:
        if self.on_timeout not in TIMEOUT_POLICIES:
            raise ValueError(f'on_timeout must be one of {TIMEOUT_POLICIES}, '
                             f'got {self.on_timeout!r}')
        if not (self.dt_nd > 0 and math.isfinite(self.dt_nd)):
            raise ValueError(f'dt_nd must be a positive finite number, got {self.dt_nd!r}')
        if int(self.substeps) < 1:
            raise ValueError(f'substeps must be >= 1, got {self.substeps!r}')
        self._steering = Steering(self.controller)

    # --- run control --------------------------------------------------------------------
    def reset(self, state_nd: np.ndarray) -> None:
        """Start a new run from ``state_nd``; step, time and counters restart at 0."""
        s = np.asarray(state_nd, dtype=np.float64).reshape(7).copy()
        if not np.all(np.isfinite(s)):
            raise ValueError('reset: the initial state is not finite')
        self.state_nd = s
        self.step_index = 0
        self.time_nd = 0.0
        self.rejected_commands = 0
        self.command_timeouts = 0
        self._latest.clear()
        self._answered = None
        self._ever_answered = False
        self.last_applied = StepRecord(0.0, 'none', False)
        self._misses_in_row = 0
        self._steering = Steering(self.controller)
        if self.sea is not None:
            self.sea.reset()
        if self.faults is not None:
            self.faults.reset()

    def set_controller(self, name: str) -> None:
        """Obey ``name`` from now on; a pending answer of the old source no longer counts."""
        if not name:
            raise ValueError('controller name must not be empty')
        self.controller = name
        latest = self._latest.get(name)
        self._answered = latest[0] if latest is not None and latest[1] == self.step_index \
            else None
        self._steering.set(self.step_index, name)

    def controller_at(self, step: int) -> str:
        """The controller that steers ``step`` of this run (whose answer to state ``step`` is
        applied there): the last one set at or before it."""
        return self._steering.at(step)

    def controller_problem(self, name: str) -> Optional[str]:
        """Why swapping to ``name`` at run time would leave the ship without commands, or None.

        A name is accepted once a command of that source arrived (any controller, also a
        user-written one with its own source name); the answer names the sources that did.
        """
        if name in self.sources_seen:
            return None
        known = ', '.join(f"'{s}'" for s in sorted(self.sources_seen)) or 'none yet'
        return (f"no controller publishes under '{name}' on /kcs/rudder_command (sources "
                f'heard: {known}); start it first, then swap')

    def set_wind(self, speed_mps: float, from_rad: float) -> bool:
        """Store the wind to apply (SI, direction it comes FROM); False if not finite/valid."""
        if not (math.isfinite(speed_mps) and math.isfinite(from_rad) and speed_mps >= 0.0):
            return False
        self.wind_speed_mps = float(speed_mps)
        self.wind_from_rad = float(from_rad)
        return True

    def set_sea(self, sea: Optional[SeaState]) -> None:
        """Apply ``sea`` (validated) from the next step on; None goes back to set_wind's wind.
        A new sea restarts its gusts at the current time's realisation of its seed."""
        self.sea = None if sea is None else SeaSampler(sea)

    def _step_inputs(self) -> dict:
        """Disturbance inputs of step_nd for the step starting now (and the SI record)."""
        if self.sea is not None:
            inputs = self.sea.inputs(self.time_s, self.dt_nd * c.TIME_SCALE_S)
            if not self.wind_enabled:
                inputs.update(wind_speed_nd=0.0, wind_model='paper')
            self.wind_speed_mps = inputs['wind_speed_nd'] * c.U_DES_MPS
            self.wind_from_rad = float(wind_from_to_rad(inputs['wind_to_rad']))
            self.current_speed_mps = inputs['current_speed_nd'] * c.U_DES_MPS
            self.current_to_rad = inputs['current_to_rad']
            return inputs
        if self.wind_enabled and self.wind_speed_mps > 0.0:
            return {'wind_speed_nd': self.wind_speed_mps / c.U_DES_MPS,
                    'wind_to_rad': wind_from_to_rad(self.wind_from_rad)}
        return {'wind_speed_nd': 0.0, 'wind_to_rad': 0.0}

    # --- commands -------------------------------------------------------------------------
    def submit_command(self, source: str, rudder_rad: float, step: int) -> CommandVerdict:
        """Take a command of ``source`` answering state ``step``."""
        self.sources_seen.add(str(source))
        if not math.isfinite(rudder_rad):
            self.rejected_commands += 1
            return CommandVerdict(False, False, reason=f'non-finite rudder angle {rudder_rad!r}'
                                  f' from {source!r}')
        saturated = abs(rudder_rad) > self.rudder_limit_rad
        value = sat(float(rudder_rad), self.rudder_limit_rad)
        self._latest[source] = (value, int(step))
        pending = source == self.controller and int(step) == self.step_index
        if pending:
            self._answered = value
            self._ever_answered = True
        return CommandVerdict(True, pending, saturated)

    @property
    def answered(self) -> bool:
        """True once the active controller answered the current state (lockstep)."""
        return self._answered is not None

    @property
    def ever_answered(self) -> bool:
        """True once the active controller answered any state of this run."""
        return self._ever_answered

    def latest_command(self, source: Optional[str] = None) -> Optional[float]:
        """The latest accepted command of ``source`` (default: the active one), or None."""
        entry = self._latest.get(source or self.controller)
        return None if entry is None else entry[0]

    # --- stepping --------------------------------------------------------------------------
    def _timeout_command(self) -> StepRecord:
        self.command_timeouts += 1
        self._misses_in_row += 1
        if self.on_timeout == 'amidships' or (
                self.hold_limit_steps and self._misses_in_row > self.hold_limit_steps):
            return StepRecord(0.0, 'amidships', True)
        return StepRecord(self.last_applied.rudder_command_rad, 'hold', True)

    def advance(self, timed_out: bool = False, use_latest: bool = False) -> StepRecord:
        """Advance one step of ``dt_nd`` and return the command that was applied.

        Lockstep: call with ``timed_out=False`` once :attr:`answered`, or ``timed_out=True``
        when the wait ran out (a counted miss). Real time: ``use_latest=True`` applies the
        latest command of the active source (a timeout if it has none or it is stale; the node
        decides staleness and passes ``timed_out``). The command then passes :attr:`faults`;
        a step without one is a miss (hold, at most ``hold_limit_steps`` in a row, or 0).
        """
        if timed_out:
            fresh = None
        elif use_latest:
            fresh = self.latest_command()
        elif self._answered is not None:
            fresh = self._answered
        else:
            raise RuntimeError('advance() in lockstep before the active controller answered; '
                               'pass timed_out=True for a miss')
        if self.faults is not None:
            fresh = self.faults.deliver(self.step_index, fresh)
        if fresh is None:
            record = self._timeout_command()
        else:
            record = StepRecord(fresh, self.controller, False)
            self._misses_in_row = 0
        # May raise ModelDomainError: the node reports it and stops stepping.
        self.state_nd = step_nd(self.state_nd, record.rudder_command_rad, self.dt_nd,
                                substeps=self.substeps, **self._step_inputs())
        self.step_index += 1
        self.time_nd += self.dt_nd
        self.last_applied = record
        latest = self._latest.get(self.controller)
        self._answered = latest[0] if latest is not None and latest[1] == self.step_index \
            else None
        return record

    @property
    def time_s(self) -> float:
        """Simulation time in full-scale seconds."""
        return self.time_nd * c.TIME_SCALE_S


__all__ = ['SimulatorCore', 'CommandVerdict', 'StepRecord', 'TIMEOUT_POLICIES',
           'ModelDomainError']
