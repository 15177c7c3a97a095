"""The NMPC node in the graph: `run_scenario --controller nmpc` in lockstep records the run
that the in-process NMPC (`run_closed_loop` with the same NMPCController) makes, state for
state, and the comparison reads it as an NMPC run."""
from __future__ import annotations

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: A smooth path: there the NMPC's decisions are smooth in the state, so the 1-ulp rounding of
#: the state message cannot grow (on the quadrant scenarios' saturated first turn it does).
SCENARIO = 'ellipse_calm'


def _in_process():
    from kcs_guidance.runner import run_closed_loop
    from kcs_nmpc.nmpc import NMPCController

    ref = run_closed_loop(SCENARIO, NMPCController())
    assert ref.termination == 'finished'
    return ref


def test_nmpc_node_in_lockstep_equals_the_in_process_run(tmp_path, monkeypatch):
    from kcs_common import messages as m
    from kcs_experiments.comparison.loading import analyse_run
    from kcs_experiments.scenario_runner import run_scenario
    from kcs_recording import bag_io

    monkeypatch.setenv('KCS_LOG_DIR', str(tmp_path / 'logs'))
    summary = run_scenario(SCENARIO, 'nmpc', tmp_path / 'nmpc', attempts=1)
    assert summary['completed'] and summary['end_reason'] == 'finished', summary
    run = bag_io.read_run(tmp_path / 'nmpc')
    n = summary['steps'] + 1
    assert run.state.step.tolist() == list(range(n))
    status = run.status[m.TOPIC_NMPC_STATUS]
    k_end = int(status.step[np.argmax(status.finished)])
    ref = _in_process()
    assert status.finished.any() and len(ref.x_L) == k_end + 1, (len(ref.x_L), k_end, n)
    np.testing.assert_allclose(run.state.x_L[:k_end + 1], ref.x_L, atol=1e-9)
    np.testing.assert_allclose(run.state.y_L[:k_end + 1], ref.y_L, atol=1e-9)
    assert set(run.state.controller) <= {'nmpc', 'none'}, set(run.state.controller)
    result = analyse_run(tmp_path / 'nmpc')
    assert result.controller == 'nmpc'
    assert result.metrics['rms_cte_L'] == pytest.approx(ref.metrics['rms_cte_L'], rel=1e-9)


def test_nmpc_node_refuses_a_bad_parameter_at_start(node_process):
    proc = node_process('kcs_nmpc', 'nmpc', params={'horizon_steps': 0})
    assert proc.wait_exit(120) == 2
    assert "'horizon_steps'" in proc.output()
