"""The README's results block (tools/readme_results.py) against the generated results."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from kcs_common.results import write_results

ROOT = Path(__file__).resolve().parents[2]
TOOL = ROOT / 'tools' / 'readme_results.py'
#: the table's sections (one row each when nothing is generated), read from the tool
N_SECTIONS = TOOL.read_text().split('SECTIONS: List[tuple] = [', 1)[1].split(']\n', 1)[0].count(
    "\n    ('")


def _tool(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(TOOL), *map(str, args)], capture_output=True,
                          text=True, timeout=120)


def _readme(tmp_path: Path) -> Path:
    path = tmp_path / 'README.md'
    path.write_text('# x\n\n<!-- results:begin -->\nold\n<!-- results:end -->\n\nafter\n')
    return path


def test_the_committed_readme_agrees_with_the_committed_results():
    done = _tool('--check', '--readme', ROOT / 'README.md', '--results', ROOT / 'docs/results')
    assert done.returncode == 0, done.stderr


def test_a_readme_that_disagrees_fails_the_check(tmp_path):
    readme = tmp_path / 'README.md'
    readme.write_text((ROOT / 'README.md').read_text().replace(
        '<!-- results:end -->', '| a row typed by hand |\n<!-- results:end -->'))
    done = _tool('--check', '--readme', readme, '--results', ROOT / 'docs/results')
    assert done.returncode == 1 and 'disagrees' in done.stderr


def test_results_not_generated_yet_are_rows_that_say_so(tmp_path):
    readme = _readme(tmp_path)
    assert _tool('--write', '--readme', readme, '--results', tmp_path / 'none').returncode == 0
    text = readme.read_text()
    assert 'old' not in text and text.endswith('<!-- results:end -->\n\nafter\n')
    assert text.count('not generated yet') == N_SECTIONS
    assert 'not generated yet: `python -m training.benchmark`' in text
    assert _tool('--check', '--readme', readme, '--results', tmp_path / 'none').returncode == 0


def _benchmark_figures() -> dict:
    def group(ratio, rms, rudder, done, seeds=1):
        return {'n_seeds': seeds, 'ratio_to_reference': ratio, 'rms_cte_L': rms,
                'mean_abs_rudder_deg': rudder, 'n_completed': done, 'n_paths': 24}
    return {'reference': 'pd_tuned', 'wall_s': 1.0, 'conditions': {'calm': {
        'pd_tuned': group(1.0, 0.359, 8.29, 20.0),
        'sac_paper': dict(group(0.98, 0.398, 8.65, 23.3333, seeds=3), n_completed_v2=24.0)}}}


def _demo_figures() -> dict:
    cases = [{'path': 'ellipse', 'wind': 'calm', 'controller': c, 'rms_cte_L': rms,
              'mean_abs_rudder_deg': rud, 'completed': True}
             for c, rms, rud in (('pd', 0.2, 3.03), ('ddpg', 0.1, 7.59))]
    return {'cases': cases, 'cross_check_max_diff_L': 1.7e-16, 'not_completed': [],
            'policy': 'ddpg_paper', 'wall_s': 100.0}


def test_benchmark_and_demo_rows_show_error_and_rudder_side_by_side(tmp_path):
    results = tmp_path / 'results'
    write_results('benchmark', _benchmark_figures(), 'python -m training.benchmark', results)
    write_results('demo', _demo_figures(), 'python -m kcs_experiments.demo', results)
    readme = _readme(tmp_path)
    assert _tool('--write', '--readme', readme, '--results', results).returncode == 0
    lines = readme.read_text().splitlines()
    sac = next(line for line in lines if 'sac_paper, 3 seeds' in line)
    assert '| 0.398 | 8.65 |' in sac and 'to pd_tuned **0.98**' in sac and '23.3 (v2: 24) of 24' in sac
    demo = next(line for line in lines if 'ellipse, calm' in line)
    assert '| 0.200 / 0.100 | 3.03 / 7.59 |' in demo and 'DDPG -50.0 % RMS' in demo
    assert '](docs/results/demo.json)' in demo and 'cores, load' in demo
    assert _tool('--check', '--readme', readme, '--results', results).returncode == 0
    write_results('demo', dict(_demo_figures(), policy='other'), 'x', results)
    assert _tool('--check', '--readme', readme, '--results', results).returncode == 1


def test_bad_input_is_exit_2_naming_the_problem(tmp_path):
    no_block = tmp_path / 'README.md'
    no_block.write_text('# no markers\n')
    done = _tool('--check', '--readme', no_block, '--results', tmp_path)
    assert done.returncode == 2 and 'expected one <!-- results:begin -->' in done.stderr
    results = tmp_path / 'results'
    write_results('benchmark', {'reference': 'pd_tuned'}, 'x', results)
    done = _tool('--write', '--readme', _readme(tmp_path), '--results', results)
    assert done.returncode == 2 and "result 'benchmark': figures lack" in done.stderr
    assert 'Traceback' not in done.stderr
