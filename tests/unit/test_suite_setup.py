"""How the suite itself runs: `tools/run_tests.sh` (test processes side by side) and the ROS
domain of each test process (tests/conftest.py, roskit)."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

import roskit

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize('forced, worker, expected', [
    ('', '', ''),            # none forced: conftest picks a free domain
    ('', 'gw1', ''),
    ('40', '', '40'),        # one test process
    ('40', 'gw0', '40'),     # pytest-xdist workers: one domain each
    ('40', 'gw3', '43'),
])
def test_a_forced_domain_is_one_per_test_process(monkeypatch, forced, worker, expected):
    monkeypatch.setenv('KCS_TEST_DOMAIN_ID', forced)
    monkeypatch.setenv('PYTEST_XDIST_WORKER', worker)
    assert roskit.forced_domain_id() == expected


def test_this_test_process_runs_in_a_domain_of_its_own():
    # The domain every node process inherits is one this test process holds the machine-wide
    # lock of: another test process (xdist's other worker, another run) cannot take it.
    import fcntl

    domain = int(os.environ['ROS_DOMAIN_ID'])
    assert 0 <= domain <= 101
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    if roskit.forced_domain_id():
        pytest.skip('KCS_TEST_DOMAIN_ID forces the domain: no lock is taken')
    with open(roskit.DOMAIN_LOCK_DIR / f'{domain}.lock', 'w') as other:
        with pytest.raises(OSError):
            fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)


@pytest.mark.parametrize('workers', ['two', '0', '-1', '1.5'])
def test_run_tests_refuses_a_bad_worker_count_before_pytest_starts(workers):
    proc = subprocess.run(['bash', str(ROOT / 'tools' / 'run_tests.sh'), '--collect-only'],
                          env={**os.environ, 'KCS_TEST_WORKERS': workers},
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert f"KCS_TEST_WORKERS must be a whole number >= 1, not '{workers}'" in proc.stderr
    assert 'collected' not in proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize('extra, parallel', [
    ([], True),
    (['-s'], False),             # a test's own output: xdist's workers would keep it
    (['-vs'], False),
    (['--pdb'], False),          # the debugger needs the terminal
])
def test_run_tests_goes_to_one_process_for_output_and_the_debugger(extra, parallel):
    # The five quick tests above, run (xdist leaves a --collect-only to one process anyway).
    proc = subprocess.run(['bash', str(ROOT / 'tools' / 'run_tests.sh'), *extra,
                           str(Path(__file__).resolve()), '-k', 'forced'],
                          env={**os.environ, 'KCS_TEST_WORKERS': '2'},
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert '5 passed' in proc.stdout, proc.stdout[-2000:]
    assert ('created: 2/2 workers' in proc.stdout) == parallel, proc.stdout[-2000:]
