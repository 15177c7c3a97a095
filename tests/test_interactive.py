"""The README's interactive commands, run as processes: the run follows the scenario.

The simulator is started in real time with no start given (it comes up at the origin heading
north); the path node puts the ship at the scenario's start through /simulator/reset; the
recorder records; the simulator ends itself at the end of the path (`at_path_end:=stop`).
The recording must start at the scenario's start and complete the path with the RMS
cross-track error of `run_scenario` in lockstep (the reproduction's reference), both read by
`compare.analyse_run`.

Tolerance on the RMS: 2 % of the lockstep value. A real-time run applies, at each tick of
the wall timer, the latest command of the controller; when the answer to state k comes after
the tick that advances state k (a busy machine, or a tick shorter than the ILOS + PD round
trip), that step applies the answer to state k - 1, one decision period (5.59 s) late.
Measured here on the ellipse (260 steps): at 50x and 200x real time the RMS equals the
lockstep run's to six digits (0.203420 L, no miss: every step applied its own answer); at
1000x (5.6 ms of wall time per step, so that many steps are late) it is 0.204028 L, +0.3 %.
2 % is six times that near-worst case of late steps, and still an order below the PD-ILOS
vs DDPG differences the report draws conclusions from; a run that misses commands for
seconds (held rudder) fails it, as it should. The start must be exact (the reset sets it; 1 mm).
"""
from __future__ import annotations

import math

import pytest

pytestmark = pytest.mark.ros

SCENARIO = 'ellipse_calm'
SPEED_UP = 100.0         # simulated seconds per wall second: 56 ms of wall time per step
RMS_REL_TOLERANCE = 0.02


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


def test_readme_interactive_run_follows_the_scenario(node_process, tmp_path):
    from kcs_bringup.compare import analyse_run, clean_samples
    from kcs_bringup.scenario_runner import run_scenario
    from kcs_guidance.paths import load_scenario
    from kcs_recording import bag_io
    from kcs_sim import constants as c

    sc = load_scenario(SCENARIO)
    bag = tmp_path / 'my_run'
    sim, others = _interactive_graph(node_process, bag)
    code = sim.wait_exit(600)
    logs = '\n'.join(p.output()[-1500:] for p in [sim] + others)
    assert code == 0, logs
    assert 'path finished at step' in sim.output(), sim.output()[-2000:]
    for proc in others:                  # the recorder last, as the README says
        proc.stop()
    path_log = others[0].output()
    assert "ship set to the scenario's start" in path_log, path_log

    data = bag_io.read_run(bag)
    run = analyse_run(bag)
    x0, y0 = run.x_L[0], run.y_L[0]
    start_error_L = math.hypot(x0 - sc.start_x_L, y0 - sc.start_y_L)
    heading0 = data.state.heading_rad[clean_samples(data)[0][0]]

    ref = run_scenario(SCENARIO, 'pd', tmp_path / 'lockstep', log=lambda *a: None)
    assert ref['completed'], ref
    ref_run = analyse_run(tmp_path / 'lockstep')
    rms, rms_ref = run.metrics['rms_cte_L'], ref_run.metrics['rms_cte_L']
    timeouts = int(data.state.command_timeouts[-1])
    print(f'\ninteractive ({SPEED_UP:g}x real time): start error {start_error_L * c.L_M:.2e} m,'
          f' resets seen {len(data.resets)}, misses {timeouts}, steps {len(run.time_s)}, '
          f'RMS {rms:.6f} L; lockstep run_scenario: steps {len(ref_run.time_s)}, '
          f'RMS {rms_ref:.6f} L; difference {100 * (rms - rms_ref) / rms_ref:+.3f} %')
    assert start_error_L * c.L_M < 1e-3, (x0, y0)            # 1 mm at full scale
    assert heading0 == pytest.approx(sc.start_psi_rad, abs=1e-9)
    assert run.completed, run.metrics
    assert run.path == 'ellipse' and run.controller == 'pd', (run.path, run.controller)
    assert rms == pytest.approx(rms_ref, rel=RMS_REL_TOLERANCE)
