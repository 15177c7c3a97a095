"""Tests of `kcs_experiments.compare` and its parts (kcs_experiments.comparison), on
recordings built in the test with known values."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from bagkit import write_bag

DT_S = 5.587936818          # the simulator's step period (0.3 L/U)
N = 41                      # samples: x from 0 to 20 L in steps of 0.5 L
START_L = (0.0, 0.0)
WAYPOINTS_L = [[10.0, 0.0], [20.0, 0.0]]   # a straight path due north


def straight_run(path, offset_east_L, rudder_deg, controllers=None, extra=()):
    """A recording of a ship running north parallel to the path, ``offset_east_L`` beside it."""
    from kcs_interfaces.msg import ShipState
    from kcs_common import messages as m
    from kcs_sim.constants import L_M, U_DES_MPS

    items = [('/kcs/path', m.waypoint_path_msg('line', START_L, WAYPOINTS_L), 0)]
    for k in range(N):
        t = k * DT_S
        ns = int(round(t * 1e9))
        s = ShipState(step=k, x_north_m=0.5 * k * L_M, y_east_m=offset_east_L * L_M,
                      surge_mps=U_DES_MPS, speed_mps=U_DES_MPS,
                      rudder_angle_rad=math.radians(rudder_deg(k)),
                      controller=controllers(k) if controllers else 'pd')
        s.header.stamp = m.seconds_to_stamp(t)
        items += [('/clock', m.clock_msg(t), ns), ('/kcs/state', s, ns)]
    return write_bag(path, sorted(items + list(extra), key=lambda item: item[2]))


@pytest.fixture
def runs(tmp_path):
    root = tmp_path / 'runs'
    root.mkdir()
    # PD: 1 L east of the path, constant 5 deg; labels from the folder name; not completed
    # (the waypoints are 1 L away, outside the 0.5 L success circles).
    straight_run(root / 'line_calm_pd', 1.0, lambda k: 5.0)
    # DDPG: 0.25 L west, rudder +-2 deg alternating; labels from run.yaml, which also says
    # "not completed" although the waypoints were reached: the sidecar wins.
    ddpg = straight_run(root / 'run_0007', -0.25, lambda k: 2.0 if k % 2 == 0 else -2.0)
    (ddpg / 'run.yaml').write_text(yaml.safe_dump({
        'path': 'line', 'wind': 'calm', 'controller': 'ddpg', 'completed': False,
        'real_time_factor': 42.5}))
    # A swap run: the recording's controller field changes at step 20; the sidecar's time
    # (100 s) is superseded by what the recording shows.
    swap = straight_run(root / 'swap_run', 0.5, lambda k: 1.0,
                        controllers=lambda k: 'none' if k == 0 else ('pd' if k < 20 else 'ddpg'))
    (root / 'swap_run.yaml').write_text(yaml.safe_dump({
        'path': 'line', 'wind': 'calm', 'controller': 'pd->ddpg',
        'swap': {'at_time_s': 100.0, 'from': 'pd', 'to': 'ddpg'}}))
    assert swap.is_dir()
    # Not recordings: a log folder (ignored) and an unfinished bag (skipped, named).
    (root / 'logs').mkdir()
    (root / 'logs' / 'simulator.log').write_text('hello')
    broken = straight_run(root / 'broken_calm_pd', 0.0, lambda k: 0.0)
    (broken / 'metadata.yaml').unlink()
    return root


def _assert_known_cases(cases: dict) -> None:
    """The three recorded runs' numbers, as built by the `runs` fixture."""
    assert set(cases) == {'pd', 'ddpg', 'pd->ddpg'}
    pd, ddpg, swap = cases['pd'], cases['ddpg'], cases['pd->ddpg']
    assert (pd['path'], pd['wind']) == ('line', 'calm') == (ddpg['path'], ddpg['wind'])
    assert pd['bag'].endswith('line_calm_pd') and pd['labels_from'] == 'folder name'
    assert pd['rms_cte_L'] == pytest.approx(1.0, abs=1e-9)
    assert pd['max_cte_L'] == pytest.approx(1.0, abs=1e-9)
    assert pd['mean_abs_rudder_deg'] == pytest.approx(5.0)
    assert pd['rudder_rate_rms_deg_s'] == pytest.approx(0.0, abs=1e-9)
    assert pd['time_s'] == pytest.approx((N - 1) * DT_S, rel=1e-9)
    assert pd['completed'] is False and pd['waypoints_reached'] == 0
    assert 'real_time_factor' not in pd

    assert ddpg['rms_cte_L'] == pytest.approx(0.25, abs=1e-9)
    assert ddpg['mean_abs_rudder_deg'] == pytest.approx(2.0)
    assert ddpg['rudder_rate_rms_deg_s'] == pytest.approx(4.0 / DT_S)
    assert ddpg['waypoints_reached'] == 2 and ddpg['completed'] is False   # run.yaml wins
    assert ddpg['real_time_factor'] == pytest.approx(42.5)
    assert ddpg['labels_from'] == 'run.yaml'

    assert swap['rms_cte_L'] == pytest.approx(0.5, abs=1e-9)
    assert swap['completed'] is True                                        # computed
    # State 20 is the first one DDPG's command led to: that command answered state 19, so the
    # swap is at step 19 (where the new controller's first command applied).
    assert swap['swaps'] == [{'at_time_s': pytest.approx(19 * DT_S), 'at_step': 19,
                              'from': 'pd', 'to': 'ddpg', 'source': 'ShipState.controller'}]


def _assert_figures_drawn(out: Path, report: str) -> None:
    """The trajectory and time-series figures exist, are linked, and show both controllers."""
    from matplotlib.image import imread

    for name in ('line_calm_trajectory.png', 'line_calm_timeseries.png'):
        png = out / name
        assert png.is_file() and png.stat().st_size > 20_000, name
        assert f'({name})' in report
        image = imread(png)[..., :3]
        colours = np.unique((image.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
        assert len(colours) > 50 and image.std() > 0.05, name   # lines, text: not blank
        # Both controllers' colours are drawn (matplotlib tab:blue and tab:red).
        for rgb in ((31, 119, 180), (214, 39, 40)):
            close = np.all(np.abs(colours.astype(int) - rgb) <= 3, axis=1)
            assert close.any(), (name, rgb)


@pytest.mark.slow
def test_report_numbers_from_known_recordings(runs, tmp_path, capsys):
    from kcs_experiments.compare import main

    out = tmp_path / 'report'
    assert main(['--runs', str(runs), '--out', str(out)]) == 0
    summary = json.loads((out / 'summary.json').read_text())
    _assert_known_cases({c['controller']: c for c in summary['cases']})
    (comp,) = summary['comparisons']
    rel = comp['relative_difference_pct']
    assert rel['rms_cte_L'] == pytest.approx(-75.0)
    assert rel['mean_abs_rudder_deg'] == pytest.approx(-60.0)
    assert rel['rudder_rate_rms_deg_s'] is None          # PD's is 0: undefined
    assert rel['time_s'] == pytest.approx(0.0, abs=1e-9)

    report = (out / 'report.md').read_text()
    assert '| RMS cross-track error [L] | 1.000 | 0.250 | -75.0 % |' in report
    assert 'controller swap in `swap_run`: PD-ILOS -> DDPG at step 19, t = 106.2 s' in report
    assert '| swap_run | line | calm | PD-ILOS -> DDPG |' in report
    assert 'broken_calm_pd' in report and 'not finished' in report      # skipped, named
    assert 'logs' not in report.split('## All runs')[1].split('## Skipped')[0]
    printed = capsys.readouterr().out
    assert '| RMS cross-track error [L] | 1.000 | 0.250 | -75.0 % |' in printed
    _assert_figures_drawn(out, report)


def test_name_parsing_and_relative_difference():
    from kcs_experiments.comparison.analysis import relative_difference_pct
    from kcs_experiments.comparison.loading import parse_run_name

    assert parse_run_name('ellipse_calm_pd') == ('ellipse', 'calm', 'pd')
    assert parse_run_name('quadrant_1_wind_ddpg') == ('quadrant_1', 'wind', 'ddpg')
    assert parse_run_name('run7') is None
    assert relative_difference_pct(2.0, 1.84) == pytest.approx(-8.0)
    assert relative_difference_pct(0.0, 1.0) is None


def test_cli_refuses_an_empty_runs_folder(tmp_path):
    (tmp_path / 'empty').mkdir()
    res = subprocess.run([sys.executable, '-m', 'kcs_experiments.compare', '--runs',
                          str(tmp_path / 'empty'), '--out', str(tmp_path / 'report')],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert 'nothing to compare' in res.stderr and str(tmp_path / 'empty') in res.stderr


def test_several_run_folders_and_links_to_runs_are_compared_once_each(tmp_path, capsys):
    from kcs_experiments.compare import main

    first, second, elsewhere = tmp_path / 'first', tmp_path / 'second', tmp_path / 'elsewhere'
    for folder in (first, second, elsewhere):
        folder.mkdir()
    straight_run(first / 'line_calm_pd', 1.0, lambda k: 5.0)
    straight_run(elsewhere / 'line_calm_ddpg', -0.25, lambda k: 2.0)
    # `second` holds only links: one to a run kept elsewhere, one back to a run of `first`
    # (the same recording reached twice counts once), and a link to its own parent (a loop).
    (second / 'picked_ddpg').symlink_to(elsewhere / 'line_calm_ddpg')
    (second / 'again_pd').symlink_to(first / 'line_calm_pd')
    (second / 'loop').symlink_to(tmp_path)
    out = tmp_path / 'report'
    assert main(['--runs', str(first), str(second), '--out', str(out)]) == 0
    cases = json.loads((out / 'summary.json').read_text())['cases']
    assert sorted(c['controller'] for c in cases) == ['ddpg', 'pd']
    assert sorted(Path(c['bag']).name for c in cases) == ['line_calm_ddpg', 'line_calm_pd']
    (comp,) = json.loads((out / 'summary.json').read_text())['comparisons']
    assert comp['relative_difference_pct']['rms_cte_L'] == pytest.approx(-75.0)
    # A run folder given as a link works as the folder itself (runs/latest).
    (tmp_path / 'latest').symlink_to(first)
    assert main(['--runs', str(tmp_path / 'latest'), '--out', str(tmp_path / 'r2')]) == 0
    assert json.loads((tmp_path / 'r2' / 'summary.json').read_text())['cases'][0][
        'controller'] == 'pd'
    capsys.readouterr()
    # Several folders and no --out: where to write is not guessed.
    assert main(['--runs', str(first), str(second)]) == 2
    assert '--out is needed with several --runs folders' in capsys.readouterr().err
    assert main(['--runs', str(first), str(tmp_path / 'nope'), '--out', str(out)]) == 2
    assert f"{tmp_path / 'nope'}: no such folder" in capsys.readouterr().err


def test_a_swap_recorded_by_hand_is_labelled_as_a_swap(tmp_path):
    """No run.yaml, a folder name that says nothing: labels from the recording alone."""
    from kcs_experiments.comparison.loading import analyse_run, path_label_of
    from kcs_experiments.comparison.tables import controller_label

    bag = straight_run(tmp_path / 'my_run', 0.5, lambda k: 1.0,
                       controllers=lambda k: 'none' if k == 0 else ('pd' if k < 10 else 'ddpg'))
    run = analyse_run(bag)
    assert (run.path, run.wind, run.controller) == ('line', 'calm', 'pd->ddpg')
    assert run.labels_from == 'recording'
    assert controller_label(run.controller) == 'PD-ILOS -> DDPG'
    assert [(s['at_step'], s['from'], s['to']) for s in run.swaps] == [(9, 'pd', 'ddpg')]
    assert path_label_of('ellipse_calm') == 'ellipse' and path_label_of('eight') == 'eight'
    # A folder name that claims one controller while the recording shows a swap: the swap.
    bag2 = straight_run(tmp_path / 'line_calm_pd', 0.5, lambda k: 1.0,
                        controllers=lambda k: 'pd' if k < 10 else 'ddpg')
    assert analyse_run(bag2).controller == 'pd->ddpg'


def test_signed_error_heading_error_and_wind_of_a_recording(tmp_path):
    """East of a northbound path is starboard (+); a heading 5 deg east of north is +5 deg;
    the recorded wind comes back as its mean (speed, FROM direction)."""
    from kcs_interfaces.msg import ShipState
    from kcs_experiments.comparison.loading import analyse_run
    from kcs_common import messages as m
    from kcs_sim.constants import L_M, U_DES_MPS

    items = [('/kcs/path', m.waypoint_path_msg('line', START_L, WAYPOINTS_L), 0)]
    for k in range(N):
        t = k * DT_S
        s = ShipState(step=k, x_north_m=0.5 * k * L_M, y_east_m=0.5 * L_M,
                      heading_rad=math.radians(5.0), surge_mps=U_DES_MPS,
                      speed_mps=U_DES_MPS, controller='pd', wind_speed_mps=7.5,
                      wind_from_rad=math.radians(90.0))
        s.header.stamp = m.seconds_to_stamp(t)
        items.append(('/kcs/state', s, int(round(t * 1e9))))
    run = analyse_run(write_bag(tmp_path / 'line_wind_pd', items))
    np.testing.assert_allclose(run.cte_signed_L, 0.5, atol=1e-9)
    np.testing.assert_allclose(run.cte_L, 0.5, atol=1e-9)
    np.testing.assert_allclose(run.heading_error_deg, 5.0, atol=1e-9)
    speed, from_rad = run.disturbances['wind']
    assert speed == pytest.approx(7.5) and math.degrees(from_rad) == pytest.approx(90.0)
    assert 'current' not in run.disturbances


def test_a_reset_at_step_zero_starts_the_compared_run(tmp_path):
    """An interactive recording: state 0 at the origin (re-offered), then the path node's
    reset to another start at step 0 and time 0: the comparison uses the part after it."""
    from kcs_interfaces.msg import ShipState
    from kcs_experiments.comparison.loading import analyse_run
    from kcs_recording import bag_io
    from kcs_common import messages as m
    from kcs_sim.constants import L_M, U_DES_MPS

    items = [('/kcs/path', m.waypoint_path_msg('line', START_L, WAYPOINTS_L), 0)]
    origin = ShipState(step=0, x_north_m=0.0, y_east_m=-3.0 * L_M, surge_mps=U_DES_MPS,
                       controller='none')
    items += [('/kcs/state', origin, 0)] * 3          # re-offers: one state
    for k in range(N):
        t = k * DT_S
        s = ShipState(step=k, x_north_m=0.5 * k * L_M, surge_mps=U_DES_MPS,
                      controller='pd' if k else 'none')
        s.header.stamp = m.seconds_to_stamp(t)
        items.append(('/kcs/state', s, int(round(t * 1e9))))
    bag = write_bag(tmp_path / 'line_calm_pd', items)
    data = bag_io.read_run(bag)
    assert data.resets == [1] and data.repeated_states == 2
    run = analyse_run(bag)
    assert run.x_L[0] == 0.0 and run.y_L[0] == 0.0 and len(run.time_s) == N
    assert run.metrics['rms_cte_L'] == pytest.approx(0.0, abs=1e-12)


def _in_process_bag(folder, scenario: str, controller, name: str):
    """A recording of an in-process run of ``scenario``: its path, clock and ship states."""
    from kcs_common import messages as m
    from kcs_guidance.paths import load_scenario
    from kcs_guidance.runner import run_closed_loop

    sc = load_scenario(scenario)
    res = run_closed_loop(scenario, controller)
    wind_from_rad = math.radians(res.wind_from_deg) if res.wind_speed_mps else 0.0
    items = [('/kcs/path', m.waypoint_path_msg(sc.name, sc.start_xy_L, sc.waypoints_L), 0)]
    for k, (t, s) in enumerate(zip(res.time_s, res.states_nd)):
        ns = int(round(t * 1e9))
        state = m.ship_state_msg(s, step=k, time_s=t, rudder_command_rad=0.0, controller=name,
                                 wind_speed_mps=res.wind_speed_mps, wind_from_rad=wind_from_rad)
        items += [('/clock', m.clock_msg(t), ns), ('/kcs/state', state, ns)]
    return write_bag(folder / f'{scenario}_{name}', items)


def test_the_wind_label_is_clear_of_the_inset_and_inside_the_chart(tmp_path):
    """The eight in wind, PD-ILOS against DDPG: the inset (with its tick labels and title) once
    covered the wind's label; now both are measured as drawn."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from kcs_drl_agent.controller import DDPGController
    from kcs_experiments.comparison.figures import trajectory_figure
    from kcs_experiments.comparison.loading import analyse_run
    from kcs_guidance.controllers import PDILOSController

    runs = [analyse_run(_in_process_bag(tmp_path, 'eight_wind', PDILOSController(), 'pd')),
            analyse_run(_in_process_bag(tmp_path, 'eight_wind', DDPGController.from_file(),
                                        'ddpg'))]
    fig = trajectory_figure(('eight', 'wind'), runs, {})
    try:
        renderer = fig.canvas.get_renderer()
        ax = fig.axes[0]
        (inset,) = ax.child_axes
        inset_box = inset.get_tightbbox(renderer)
        chart_box = ax.get_window_extent(renderer)
        (label,) = [t for t in ax.texts if t.get_text().startswith('wind 20.0 m/s from 270')]
        label.draw(renderer)
        box = label.get_bbox_patch().get_window_extent(renderer)
        assert not box.overlaps(inset_box), (box, inset_box)
        assert chart_box.x0 <= box.x0 and box.x1 <= chart_box.x1, (box, chart_box)
        assert chart_box.y0 <= box.y0 and box.y1 <= chart_box.y1, (box, chart_box)
    finally:
        plt.close(fig)


def test_a_swap_run_is_dashed_so_the_run_it_follows_shows_through(runs, tmp_path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from kcs_experiments.comparison.figures import trajectory_figure
    from kcs_experiments.comparison.loading import analyse_run

    case_runs = [analyse_run(runs / 'line_calm_pd'), analyse_run(runs / 'swap_run')]
    fig = trajectory_figure(('line', 'calm'), case_runs, {})
    try:
        lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
        assert lines['PD-ILOS'].get_linestyle() == '-'
        assert lines['PD-ILOS -> DDPG'].get_linestyle() == '--'
    finally:
        plt.close(fig)


def test_a_path_the_controller_finished_but_not_within_the_circles_says_why(tmp_path):
    """PD-ILOS reports the path finished (its own switching circles) while the ship passed its
    waypoints 1 L off: 'completed' is no, and the report says which rule says what."""
    from kcs_interfaces.msg import GuidanceStatus
    from kcs_common import messages as m
    from kcs_experiments.comparison.loading import analyse_run

    statuses = []
    for k in range(N):
        status = GuidanceStatus(step=k, finished=k == N - 1)
        status.header.stamp = m.seconds_to_stamp(k * DT_S)
        statuses.append((m.TOPIC_GUIDANCE, status, int(round(k * DT_S * 1e9))))
    run = analyse_run(straight_run(tmp_path / 'line_calm_pd', 1.0, lambda k: 5.0,
                                   extra=statuses))
    assert run.completed is False and run.metrics['waypoints_reached'] == 0
    assert any(note.startswith('pd reported the path finished (its own switching rule), but '
                               '0 of 2 waypoints were passed within 0.5 L') for note in run.notes), \
        run.notes
    quiet = analyse_run(straight_run(tmp_path / 'quiet', 1.0, lambda k: 5.0))   # no status
    assert not any('reported the path finished' in note for note in quiet.notes)


def test_a_finish_before_the_last_reset_does_not_cut_the_last_run(tmp_path):
    """A recorder started late gets the history of the run before a reset, which finished at
    step 3: the last run is cut where its own controller finished (step 9), not at step 3."""
    from kcs_interfaces.msg import GuidanceStatus, ShipState
    from kcs_common import messages as m
    from kcs_experiments.comparison.loading import analyse_run
    from kcs_sim.constants import L_M, U_DES_MPS

    items = [('/kcs/path', m.waypoint_path_msg('line', START_L, WAYPOINTS_L), 0)]
    bag_ns = 0
    for run, (n, finish) in enumerate(((6, 3), (12, 9))):    # (states, finished from step)
        for k in range(n):
            bag_ns += 10**9
            s = ShipState(step=k, x_north_m=(0.5 * k + run) * L_M, surge_mps=U_DES_MPS,
                          controller='pd')
            s.header.stamp = m.seconds_to_stamp(k * DT_S)
            status = GuidanceStatus(step=k, finished=k >= finish)
            status.header.stamp = s.header.stamp
            items += [('/kcs/state', s, bag_ns), (m.TOPIC_GUIDANCE, status, bag_ns)]
    run = analyse_run(write_bag(tmp_path / 'line_calm_pd', items))
    assert len(run.time_s) == 10, run.notes                  # steps 0..9 of the last run
    assert any('cut at step 9' in note for note in run.notes), run.notes
