"""Generated results (kcs_common.results): the file holds the figures with the machine, the
date and the commit; it is replaced atomically; a bad name or bad figures are refused."""
from __future__ import annotations

import json
import math
import os
import subprocess
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

from kcs_common import results
from kcs_common.results import ResultsError, read_results, write_results

ROOT = Path(__file__).resolve().parents[2]


def test_the_file_holds_figures_command_machine_date_and_commit(tmp_path):
    path = write_results('sim_bench', {'ratio': 101.5, 'n': np.int64(3), 'v': np.arange(2)},
                         'python -m kcs_sim.bench --json', directory=tmp_path)
    assert path == tmp_path / 'sim_bench.json'
    doc = json.loads(path.read_text())
    assert doc['name'] == 'sim_bench' and doc['command'] == 'python -m kcs_sim.bench --json'
    assert doc['figures'] == {'ratio': 101.5, 'n': 3, 'v': [0, 1]}
    assert doc['machine']['cores'] == os.cpu_count()
    assert doc['machine']['cpu'] and doc['machine']['python'].count('.') == 2
    assert doc['machine']['numpy'] == np.__version__
    stamp = datetime.strptime(doc['date_utc'], '%Y-%m-%dT%H:%M:%SZ')
    assert stamp.replace(tzinfo=timezone.utc) <= datetime.now(timezone.utc)
    head = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', 'HEAD'], capture_output=True,
                          text=True).stdout.strip()
    assert doc['commit']['sha'] == head and isinstance(doc['commit']['dirty'], bool)
    assert read_results('sim_bench', tmp_path) == doc


def test_outside_git_the_commit_is_unknown(tmp_path):
    assert results.commit(tmp_path) == {'sha': None, 'dirty': None}


def test_a_failed_write_leaves_the_old_file_whole_and_no_temporary(tmp_path, monkeypatch):
    write_results('soak', {'runs': 1}, 'old', directory=tmp_path)

    def broken_replace(src, dst):
        raise OSError('disk full')

    monkeypatch.setattr(results.os, 'replace', broken_replace)
    with pytest.raises(OSError, match='disk full'):
        write_results('soak', {'runs': 2}, 'new', directory=tmp_path)
    assert read_results('soak', tmp_path)['figures'] == {'runs': 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ['soak.json']


@pytest.mark.parametrize('name', ['', '../escape', 'a/b', 'Demo', '1st', 'x.json', 'a b', None])
def test_a_bad_name_is_refused(tmp_path, name):
    with pytest.raises(ResultsError, match='result name'):
        write_results(name, {}, 'cmd', directory=tmp_path)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize('figures, problem', [([1, 2], 'must be a dict'),
                                              ({'x': math.nan}, 'not JSON'),
                                              ({'x': object()}, 'not JSON')])
def test_bad_figures_are_refused_naming_the_result(tmp_path, figures, problem):
    with pytest.raises(ResultsError, match=f"result 'demo': .*{problem}"):
        write_results('demo', figures, 'cmd', directory=tmp_path)
    assert not list(tmp_path.iterdir())


def test_reading_a_missing_or_broken_result(tmp_path):
    assert read_results('benchmark', tmp_path) is None
    (tmp_path / 'benchmark.json').write_text('{"name": "benchmark"')
    with pytest.raises(ResultsError, match="result 'benchmark'.*unreadable"):
        read_results('benchmark', tmp_path)
    (tmp_path / 'benchmark.json').write_text('{"name": "benchmark"}')
    with pytest.raises(ResultsError, match="no 'figures'"):
        read_results('benchmark', tmp_path)


def test_the_folder_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(results.RESULTS_DIR_ENV, str(tmp_path / 'r'))
    assert results.results_dir() == tmp_path / 'r'
    monkeypatch.delenv(results.RESULTS_DIR_ENV)
    monkeypatch.setenv('KCS_ROOT', str(tmp_path))
    assert results.results_dir() == tmp_path / 'docs' / 'results'


def test_publish_turns_a_failed_write_into_a_message(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / 'file'
    blocker.write_text('')
    monkeypatch.setenv(results.RESULTS_DIR_ENV, str(blocker / 'sub'))
    assert results.publish('demo', {}, 'cmd') is None
    assert 'results: not written' in capsys.readouterr().err


def test_the_manoeuvres_write_their_figures(tmp_path, monkeypatch):
    from kcs_sim import maneuvers

    monkeypatch.setenv(results.RESULTS_DIR_ENV, str(tmp_path))
    assert maneuvers.main([]) == 0
    doc = read_results('maneuvers', tmp_path)
    assert doc['command'] == 'python -m kcs_sim.maneuvers'
    figures = doc['figures']
    assert 2.5 < figures['turning']['starboard']['tactical_diameter_L'] < 4.0
    assert all(c['passed'] for c in figures['imo_criteria']) and len(figures['imo_criteria']) == 7


def test_the_demo_figures_keep_the_lockstep_cases_only():
    from kcs_experiments.demo import demo_figures

    case = {'path': 'ellipse', 'wind': 'calm', 'rms_cte_L': 0.2, 'mean_abs_rudder_deg': 3.0,
            'completed': True, 'bag': '/tmp/x'}
    summary = {'cases': [dict(case, controller='pd'), dict(case, controller='ddpg'),
                         dict(case, controller='pd->ddpg')]}
    figures = demo_figures(summary, 1e-16, [], None, 12.34)
    assert [c['controller'] for c in figures['cases']] == ['pd', 'ddpg']
    assert 'bag' not in figures['cases'][0] and figures['wall_s'] == 12.3
    json.dumps(figures, allow_nan=False)
