"""The README's interactive commands, run as processes: the run follows the scenario.

The simulator is started in real time with no start given (it comes up at the origin heading
north); the path node puts the ship at the scenario's start through /simulator/reset; the
recorder records; the simulator ends itself at the end of the path (`at_path_end:=stop`).
The recording must start at the scenario's start (the reset sets it; 1 mm) and complete the
path; from the reset on, its track must equal the in-process run with the same steps late
(tests/late_steps.py) to 1e-9 L, and its RMS cross-track error, read by
`compare.analyse_run`, that run's to 1e-9; with no step late, also the RMS of `run_scenario`
in lockstep (the reproduction's reference).

Why not a tolerance against the lockstep run: a real-time run applies, at each tick of the
wall timer, the latest command of the controller; when the answer to state k comes after the
tick that advances state k (a busy machine, or a tick shorter than the ILOS + PD round trip),
that step applies the answer to state k - 1, one decision period (5.59 s) late. How many
steps are late depends on the machine's load: at 50x and 200x here none (0.203420 L, equal to
the lockstep run), at 1000x +0.3 %, and at 100x in a whole `make test` with both cores kept
busy +3.28 %, over the 2 % bound this test once had. The difference is printed. A step that
applied a command none of the controller's answers gives (a controller that answered
differently, or a command from elsewhere) fails the schedule check.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.ros

SCENARIO = 'ellipse_calm'
SPEED_UP = 100.0         # simulated seconds per wall second: 56 ms of wall time per step
TRACK_ATOL_L = 1e-9


def _interactive_graph(node_process, bag):
    """The README's interactive commands, in its order (simulator first, no start typed)."""
    sim = node_process('kcs_sim', 'simulator',
                       params={'mode': 'realtime', 'speed_up': int(SPEED_UP),   # an integer
                               'at_path_end': 'stop'})
    others = [node_process('kcs_guidance', 'path', params={'scenario': SCENARIO}),
              node_process('kcs_guidance', 'ilos', params={'use_sim_time': True}),
              node_process('kcs_guidance', 'pd_controller', params={'use_sim_time': True}),
              node_process('kcs_recording', 'recorder', params={'output': str(bag)})]
    return sim, others


def _run_interactive(node_process, bag) -> None:
    """Run the README's interactive graph to the end of the path, the recorder stopped last."""
    sim, others = _interactive_graph(node_process, bag)
    code = sim.wait_exit(600)
    logs = '\n'.join(p.output()[-1500:] for p in [sim] + others)
    assert code == 0, logs
    assert 'path finished at step' in sim.output(), sim.output()[-2000:]
    for proc in others:                  # the recorder last, as the README says
        proc.stop()
    path_log = others[0].output()
    assert "ship set to the scenario's start" in path_log, path_log


def _assert_starts_at_the_scenario(sc, data, run, keep) -> float:
    """The recording starts at the scenario's start, one state per step; the start error [L]."""
    from kcs_sim import constants as c

    x0, y0 = run.x_L[0], run.y_L[0]
    start_error_L = math.hypot(x0 - sc.start_x_L, y0 - sc.start_y_L)
    heading0 = data.state.heading_rad[keep[0]]
    assert start_error_L * c.L_M < 1e-3, (x0, y0)            # 1 mm at full scale
    assert heading0 == pytest.approx(sc.start_psi_rad, abs=1e-9)
    assert run.path == 'ellipse' and run.controller == 'pd', (run.path, run.controller)
    # One state per step from the reset on, nothing lost.
    assert data.state.step[keep].tolist() == list(range(len(keep))), data.state.step[keep]
    return start_error_L


def _same_late_twin(data, run, keep):
    """The in-process run with the recording's late steps; its track equals the recording's."""
    from late_steps import SameLateSteps

    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from kcs_sim import constants as c

    applied_rad = data.state.rudder_command_rad[keep[0] + 1:]
    model = SameLateSteps(PDILOSController(), applied_rad, c.RUDDER_LIMIT_RAD)
    same_late = run_closed_loop(SCENARIO, model)
    late = model.late_steps
    n = min(len(keep), len(same_late.x_L))   # the tracks first: they say why a run went astray
    np.testing.assert_allclose(data.state.x_L[keep[:n]], same_late.x_L[:n], atol=TRACK_ATOL_L)
    np.testing.assert_allclose(data.state.y_L[keep[:n]], same_late.y_L[:n], atol=TRACK_ATOL_L)
    # A run can follow its in-process twin and still miss the path: with most steps late (seen
    # at 2000x with both cores busy: answers up to 40 steps late) PD-ILOS can go astray.
    assert run.completed, (f'{len(late)} steps late (max {max(late, default=0)}): too slow a '
                           f'machine for {SPEED_UP:g}x real time', run.metrics)
    assert same_late.termination == 'finished' and len(same_late.x_L) == len(keep), \
        (same_late.termination, len(same_late.x_L), len(keep))
    return same_late, late


def test_readme_interactive_run_follows_the_scenario(node_process, tmp_path):
    from kcs_experiments.comparison.loading import analyse_run, clean_samples
    from kcs_experiments.scenario_runner import run_scenario
    from kcs_guidance.paths import load_scenario
    from kcs_recording import bag_io
    from kcs_sim import constants as c

    sc = load_scenario(SCENARIO)
    bag = tmp_path / 'my_run'
    _run_interactive(node_process, bag)
    data = bag_io.read_run(bag)
    run = analyse_run(bag)
    keep = clean_samples(data)[0]        # from the last reset to the step it finished at
    start_error_L = _assert_starts_at_the_scenario(sc, data, run, keep)
    same_late, late = _same_late_twin(data, run, keep)

    ref = run_scenario(SCENARIO, 'pd', tmp_path / 'lockstep', log=lambda *a: None)
    assert ref['completed'], ref
    ref_run = analyse_run(tmp_path / 'lockstep')
    rms, rms_ref = run.metrics['rms_cte_L'], ref_run.metrics['rms_cte_L']
    timeouts = int(data.state.command_timeouts[-1])
    print(f'\ninteractive ({SPEED_UP:g}x real time): start error {start_error_L * c.L_M:.2e} m,'
          f' resets seen {len(data.resets)}, misses {timeouts}, steps {len(run.time_s)}, '
          f'late steps {len(late)} (max {max(late, default=0)}), equal to the in-process run '
          f'with those late; RMS {rms:.6f} L; lockstep run_scenario: steps '
          f'{len(ref_run.time_s)}, RMS {rms_ref:.6f} L; difference '
          f'{100 * (rms - rms_ref) / rms_ref:+.3f} %')
    assert rms == pytest.approx(same_late.metrics['rms_cte_L'], rel=1e-9, abs=1e-12)
    if not late:
        assert rms == pytest.approx(rms_ref, rel=1e-9, abs=1e-12)
