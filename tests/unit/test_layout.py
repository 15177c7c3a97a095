"""The house rules of the code base, read from the source (no import of it):

* layers: no module imports a project package above its own layer;
* pure cores: only node modules import rclpy, and training/ never does;
* short functions: none over 60 lines (tests and tools included).
"""
from __future__ import annotations

import ast
from pathlib import Path
from typing import Dict, Iterator, Set, Tuple

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / 'ros2_ws' / 'src'

#: The project packages each package may import (besides itself). kcs_common is the ground
#: (with the generated messages of kcs_interfaces); then physics, guidance and the model-based
#: controller, the agents, recording, and on top the experiments and the live view.
_BASE = {'kcs_interfaces', 'kcs_common'}
ALLOWED: Dict[str, Set[str]] = {
    'kcs_common': {'kcs_interfaces'},
    'kcs_sim': _BASE,
    'kcs_guidance': _BASE | {'kcs_sim'},
    'kcs_nmpc': _BASE | {'kcs_sim', 'kcs_guidance'},
    'kcs_drl_agent': _BASE | {'kcs_sim', 'kcs_guidance'},
    'kcs_recording': _BASE,
    'kcs_foxglove': _BASE | {'kcs_sim'},
    'kcs_experiments': _BASE | {'kcs_sim', 'kcs_guidance', 'kcs_nmpc', 'kcs_drl_agent',
                                'kcs_recording'},
    'training': _BASE | {'kcs_sim', 'kcs_guidance', 'kcs_nmpc', 'kcs_drl_agent'},
    'ros2_standin': set(),
}
PROJECT = set(ALLOWED) | {'kcs_interfaces'}
#: Modules that are ROS nodes or node plumbing (rclpy allowed); every other module is a core.
NODE_MODULES = {'node_utils', 'recorder', 'replay', 'scenario_runner', 'foxglove_bridge'}
#: Packages that are ROS tooling as a whole (the ros2cli stand-in talks to the graph).
ROS_TOOL_PACKAGES = {'ros2_standin'}
#: Packages outside ros2_ws/src and where their modules are.
OUTSIDE_WS = {'training': ROOT / 'training', 'ros2_standin': ROOT / 'ros2_standin' / 'ros2_standin'}
MAX_FUNCTION_LINES = 60


def _modules() -> Iterator[Tuple[str, Path]]:
    for pkg in ALLOWED:
        base = OUTSIDE_WS.get(pkg, SRC / pkg / pkg)
        for path in sorted(base.rglob('*.py')):
            yield pkg, path


def _imports(path: Path) -> Set[str]:
    """Top-level names of every module imported anywhere in the file (functions included)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split('.')[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split('.')[0])
    return names


MODULES = list(_modules())


def test_the_packages_are_where_the_layers_expect_them():
    found = {p.name for p in SRC.iterdir() if (p / 'package.xml').is_file()}
    assert found == PROJECT - set(OUTSIDE_WS)
    assert len(MODULES) > 40


@pytest.mark.parametrize('pkg, path', MODULES, ids=[str(p.relative_to(ROOT)) for _, p in MODULES])
def test_no_import_runs_up_a_layer(pkg, path):
    above = (_imports(path) & PROJECT) - ALLOWED[pkg] - {pkg}
    assert not above, f'{path.relative_to(ROOT)} imports {sorted(above)}, above {pkg}'


@pytest.mark.parametrize('pkg, path', MODULES, ids=[str(p.relative_to(ROOT)) for _, p in MODULES])
def test_only_node_modules_import_rclpy(pkg, path):
    is_node = (path.stem.endswith('_node') or path.stem in NODE_MODULES
               or pkg in ROS_TOOL_PACKAGES)
    if 'rclpy' in _imports(path):
        assert pkg != 'training', f'{path.relative_to(ROOT)}: training runs without ROS'
        assert is_node, (f'{path.relative_to(ROOT)} imports rclpy but is not a node module '
                         f'(name it *_node.py or move the ROS part out of the core)')


def test_no_function_is_longer_than_60_lines():
    files = ([p for _, p in MODULES] + sorted((ROOT / 'tools').glob('*.py'))
             + sorted((ROOT / 'tests').rglob('*.py')))
    long = []
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f'{path.relative_to(ROOT)}:{node.lineno} {node.name} ({lines})')
    assert not long, 'functions over 60 lines:\n' + '\n'.join(long)
