"""`run_scenario --namespace` without a graph: the root run's nodes are as before (no
remapping, the root names), a namespaced run's are all in its namespace with its own clock,
and a bad namespace is refused with exit 2 before anything starts."""
from __future__ import annotations

import pytest


def test_root_run_nodes_are_unchanged_and_a_namespace_moves_every_name(tmp_path):
    from kcs_experiments.scenario_runner import graph_nodes, namespace_of, namespace_ros_args
    from kcs_guidance.paths import load_scenario

    sc = load_scenario('ellipse_wind')
    root = graph_nodes(sc, 'pd', tmp_path / 'r')
    assert graph_nodes(sc, 'pd', tmp_path / 'r', namespace='') == root
    sim = dict(root[-1][2])
    assert sim['finished_topic'] == '/kcs/guidance'
    assert namespace_ros_args(namespace_of('')) == [] == namespace_ros_args(namespace_of('/'))

    ns = namespace_of('ship1')
    assert ns == '/ship1'
    ship = graph_nodes(sc, 'ddpg', tmp_path / 's', namespace=ns)
    assert ship[-1][2]['finished_topic'] == '/ship1/kcs/agent/status'
    assert {exe for _, exe, _ in ship} == {'recorder', 'path', 'wind', 'agent', 'simulator'}
    assert namespace_ros_args(ns) == ['-r', '__ns:=/ship1', '-r', '/clock:=/ship1/clock']


@pytest.mark.parametrize('bad', ['/ship-1', '1ship', '/a//b'])
def test_a_bad_namespace_is_refused_with_exit_2(tmp_path, capsys, bad):
    from kcs_experiments.scenario_runner import main

    out = tmp_path / 'run'
    assert main(['--scenario', 'quadrant_1', '--out', str(out), '--namespace', bad]) == 2
    err = capsys.readouterr().err
    assert f"--namespace '{bad}' is not a ROS namespace" in err and 'Traceback' not in err
    assert not out.exists()
