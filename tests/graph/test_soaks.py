"""The soaks, opt-in (`-m soak`; deselected otherwise, tests/conftest.py): a few rounds of each,
as a check that passes or fails. Their long runs stay commands of tools/ (`tools/soak.py --runs
100` writes docs/results/soak.json; `tools/ctrl_c_soak.py --runs 40`), run by hand.

    bash tools/run_tests.sh tests/graph/test_soaks.py -m soak
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [pytest.mark.ros, pytest.mark.soak, pytest.mark.timeout(1800)]


def _tool(*args: str, timeout_s: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout_s, env=dict(os.environ))


def test_consecutive_recorded_runs_finish_with_complete_recordings(tmp_path):
    res = _tool('tools/soak.py', '--runs', '4', '--out', str(tmp_path / 'soak'), timeout_s=1500)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    (line,) = [x for x in res.stdout.splitlines() if x.startswith('SUMMARY ')]
    summary = json.loads(line[len('SUMMARY '):])
    assert summary['runs'] == 4 and summary['not_finished'] == 0, summary
    assert summary['lost_states'] == 0 and summary['unreadable'] == 0, summary


@pytest.mark.parametrize('mode', [[], ['--at-start'], ['--with-recorder']],
                         ids=['running', 'at-start', 'with-recorder'])
def test_ctrl_c_ends_every_node_cleanly(mode):
    res = _tool('tools/ctrl_c_soak.py', '--runs', '5', '--domain', os.environ['ROS_DOMAIN_ID'],
                *mode, timeout_s=1500)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert ': 0 unclean ends' in res.stdout, res.stdout[-3000:]
