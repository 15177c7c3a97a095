"""Fault injection between controller and ship (kcs_sim.faults) and the simulator's defined
behaviour on a miss: hold the last command for at most hold_limit_steps, then amidships."""
from __future__ import annotations

import numpy as np
import pytest

from kcs_sim.faults import FaultConfig, FaultStage
from kcs_sim.simulator_core import SimulatorCore


def _drive(core: SimulatorCore, n: int) -> list:
    """Answer each state k with 0.01 (k + 1) rad; return (source, rudder) applied per step."""
    out = []
    for _ in range(n):
        core.submit_command('pd', 0.01 * (core.step_index + 1), core.step_index)
        rec = core.advance()
        out.append((rec.source, round(rec.rudder_command_rad, 12)))
    return out


def test_latency_delivers_the_command_of_state_k_at_step_k_plus_d():
    core = SimulatorCore(faults=FaultStage(FaultConfig(latency_steps=2)))
    applied = _drive(core, 6)
    assert applied == [('hold', 0.0), ('hold', 0.0), ('pd', 0.01), ('pd', 0.02), ('pd', 0.03),
                       ('pd', 0.04)]
    assert core.command_timeouts == 2


def test_drops_are_seeded_held_and_near_their_probability():
    def run(seed):
        core = SimulatorCore(faults=FaultStage(FaultConfig(drop_probability=0.1, seed=seed)))
        return _drive(core, 2000), core

    a, core = run(7)
    b, _ = run(7)
    c, _ = run(8)
    assert a == b and a != c
    dropped = [k for k, (src, _) in enumerate(a) if src == 'hold']
    assert 0.07 < len(dropped) / len(a) < 0.13 and core.faults.dropped == len(dropped)
    for k in dropped:   # a lost command: the previous one is held
        assert a[k][1] == (a[k - 1][1] if k > 0 else 0.0)


def test_a_frozen_controller_is_held_for_the_limit_then_amidships():
    core = SimulatorCore(faults=FaultStage(FaultConfig(freeze_at_step=5)), hold_limit_steps=3)
    applied = _drive(core, 10)
    assert applied[:5] == [('pd', 0.01 * (k + 1)) for k in range(5)]
    assert applied[5:8] == [('hold', 0.05)] * 3
    assert applied[8:] == [('amidships', 0.0)] * 2
    assert core.command_timeouts == 5


def test_without_a_hold_limit_a_miss_is_held_as_before():
    core = SimulatorCore(faults=FaultStage(FaultConfig(freeze_at_step=2)))
    assert _drive(core, 8)[2:] == [('hold', 0.02)] * 6


def test_a_fresh_command_ends_the_miss_count():
    core = SimulatorCore(hold_limit_steps=1)
    core.submit_command('pd', 0.2, 0)
    core.advance()
    assert core.advance(timed_out=True).source == 'hold'
    assert core.advance(timed_out=True).source == 'amidships'
    core.submit_command('pd', 0.3, core.step_index)
    assert core.advance().source == 'pd'
    assert core.advance(timed_out=True).source == 'hold'


@pytest.mark.parametrize('bad', [dict(latency_steps=-1), dict(latency_steps=1.5),
                                 dict(drop_probability=1.5), dict(drop_probability=float('nan')),
                                 dict(freeze_at_step=-2)])
def test_bad_fault_configs_are_refused(bad):
    with pytest.raises(ValueError):
        FaultConfig(**bad)


@pytest.mark.parametrize('name', ['pd', 'ddpg'])
def test_the_fault_loop_without_faults_equals_the_in_process_runner(name):
    from kcs_drl_agent.controller import DDPGController
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from training.faults import run_with_faults

    make = PDILOSController if name == 'pd' else DDPGController.from_file
    ours = run_with_faults('ellipse_calm', make(), FaultConfig())
    ref = run_closed_loop('ellipse_calm', make())
    assert ref.termination == 'finished' and ours['finished']
    np.testing.assert_array_equal(ours['states_nd'], ref.states_nd)


def test_latency_makes_pd_ilos_work_harder():
    from training.faults import CONDITIONS, case_row

    rows = {label: case_row('ellipse_calm', 'pd', label, cfg, [0], 3)
            for label, cfg in CONDITIONS}
    assert rows['latency 3 steps']['mean_abs_rudder_deg'] > \
        2 * rows['none']['mean_abs_rudder_deg']
    assert rows['latency 3 steps']['time_s'] > rows['none']['time_s']
    assert rows['10 % drops']['misses'] > 0 and rows['none']['misses'] == 0
