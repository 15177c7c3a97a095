"""`ros2 run kcs_experiments compare`: PD-ILOS vs DDPG from recordings only.

    ros2 run kcs_experiments compare --runs runs/ --out runs/report
    python -m kcs_experiments.compare --runs runs/ --out runs/report

Reads every rosbag2 recording (a folder with metadata.yaml) under ``--runs``, takes its labels
(path, wind, controller) from a ``run.yaml`` sidecar inside the bag folder or beside it
(``<bag>.yaml``; written by the scenario runner) or else from the folder name
``<path>_<wind>_<controller>`` (``ellipse_calm_pd``, ``quadrant_1_calm_ddpg``), and computes the
metrics of `kcs_guidance.metrics` on the recorded ship state against the planned path of the
recording (/kcs/path: the polyline start -> waypoints). Writes into ``--out``:

- ``report.md``: per case (path, wind) the table PD-ILOS vs DDPG with the relative difference
  (DDPG vs PD, in %), the table of every run, the controller swaps, the figures;
- ``summary.json``: ``{"cases": [{path, wind, controller, bag, rms_cte_L, max_cte_L,
  mean_abs_rudder_deg, rudder_rate_rms_deg_s, time_s, completed, ...}], "comparisons": [...]}``;
- per case ``<path>_<wind>_trajectory.png`` (the paper's Fig. 3-7 style: chart view, east to
  the right and north up, equal aspect, waypoints with their 0.5 L success circles, start,
  direction-of-travel arrow heads, a zoomed inset where the tracks lie farthest from the path,
  wind and current arrows where the recording has them) and ``<path>_<wind>_timeseries.png``
  (signed cross-track error, heading error to the path and rudder angle against time).

A controller swap (the ShipState.controller field changing along the run, else the sidecar's
``swap: {at_time_s, from, to}``) is marked on the figures and listed in the report. The table
is printed too. Exit codes: 0 done, 2 nothing to compare or a bad argument.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import yaml

from kcs_guidance.metrics import (REACH_TOLERANCE_L, compute_metrics,
                                  path_cross_track_error_L, path_heading_error_rad)
from kcs_guidance.paths import polyline_L
from kcs_recording import bag_io

from kcs_common.messages import STATUS_TOPIC_OF  # noqa: E402  (the one map: source -> status topic)

CONTROLLER_LABELS = {'pd': 'PD-ILOS', 'ddpg': 'DDPG'}
BASELINE, CHALLENGER = 'pd', 'ddpg'
#: ShipState.controller values that name no controller (start, command timeouts).
NOT_CONTROLLERS = ('', 'none', 'hold', 'amidships')
SIDECAR_NAMES = ('run.yaml',)
#: (key in summary.json, row label in the report, format) of the compared metrics.
METRIC_ROWS = (
    ('rms_cte_L', 'RMS cross-track error [L]', '{:.3f}'),
    ('max_cte_L', 'max cross-track error [L]', '{:.3f}'),
    ('mean_abs_rudder_deg', 'mean abs rudder [deg]', '{:.2f}'),
    ('rudder_rate_rms_deg_s', 'rudder rate RMS [deg/s]', '{:.3f}'),
    ('time_s', 'time [s]', '{:.0f}'),
)
_COLORS = {'pd': 'tab:blue', 'ddpg': 'tab:red'}
_OTHER_COLORS = ('tab:green', 'tab:purple', 'tab:orange', 'tab:brown', 'tab:olive')


class CompareError(ValueError):
    """Nothing to compare, or a run cannot be used (the message says which and why)."""


@dataclass
class Run:
    """One recording with its labels, series and metrics."""

    name: str
    bag: Path
    path: str
    wind: str
    controller: str
    labels_from: str
    sidecar: Dict[str, Any]
    time_s: np.ndarray
    x_L: np.ndarray
    y_L: np.ndarray
    rudder_deg: np.ndarray
    cte_L: np.ndarray
    start_L: np.ndarray
    waypoints_L: np.ndarray
    metrics: Dict[str, Any]
    completed: bool
    swaps: List[Dict[str, Any]] = field(default_factory=list)
    notes: List[str] = field(default_factory=list)
    #: signed cross-track error to the planned path [L] (+ = ship to starboard of it)
    cte_signed_L: Optional[np.ndarray] = None
    #: heading relative to the planned path's nearest segment [deg] (+ = to starboard)
    heading_error_deg: Optional[np.ndarray] = None
    #: recorded disturbances: {'wind': (speed m/s, FROM rad), 'current': (speed m/s, TO rad)}
    disturbances: Dict[str, Tuple[float, float]] = field(default_factory=dict)

    @property
    def case(self) -> Tuple[str, str]:
        return (self.path, self.wind)

    def summary(self) -> Dict[str, Any]:
        """The run's entry of summary.json."""
        out: Dict[str, Any] = {'path': self.path, 'wind': self.wind,
                               'controller': self.controller, 'bag': str(self.bag)}
        for key, _, _ in METRIC_ROWS:
            out[key] = _finite_or_none(self.metrics[key])
        out['completed'] = bool(self.completed)
        out['time_to_last_waypoint_s'] = _finite_or_none(self.metrics['time_to_last_waypoint_s'])
        if 'real_time_factor' in self.sidecar:
            out['real_time_factor'] = _finite_or_none(self.sidecar['real_time_factor'])
        out['waypoints_reached'] = int(self.metrics['waypoints_reached'])
        out['n_waypoints'] = int(self.metrics['n_waypoints'])
        out['n_samples'] = int(self.metrics['n_samples'])
        out['labels_from'] = self.labels_from
        if self.swaps:
            out['swaps'] = self.swaps
        return out


def _finite_or_none(value) -> Optional[float]:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


# --- finding and labelling runs ------------------------------------------------------------
def find_bags(runs_dir: Path, exclude: Sequence[Path] = ()) -> List[Path]:
    """Folders under ``runs_dir`` (itself included) that hold a recording, sorted.

    A recording is a folder with metadata.yaml, or with an .mcap file (an unfinished one,
    reported later as such).
    """
    excluded = [p.resolve() for p in exclude]
    found = set()
    for marker in list(runs_dir.rglob('metadata.yaml')) + list(runs_dir.rglob('*.mcap')):
        folder = marker.parent.resolve()
        if any(folder == e or e in folder.parents for e in excluded):
            continue
        found.add(folder)
    return sorted(found)


def load_sidecar(bag: Path) -> Tuple[Dict[str, Any], Optional[Path]]:
    """The run.yaml of ``bag`` (inside the folder, else ``<bag>.yaml`` beside it), or {}."""
    candidates = [bag / n for n in SIDECAR_NAMES] + [bag.parent / f'{bag.name}.yaml']
    for path in candidates:
        if path.is_file():
            try:
                data = yaml.safe_load(path.read_text()) or {}
            except yaml.YAMLError as exc:
                raise CompareError(f'{path}: not YAML ({exc})') from None
            if not isinstance(data, dict):
                raise CompareError(f'{path}: expected a mapping, got {type(data).__name__}')
            return data, path
    return {}, None


def parse_run_name(name: str) -> Optional[Tuple[str, str, str]]:
    """(path, wind, controller) from ``<path>_<wind>_<controller>``; None if it does not fit."""
    parts = name.split('_')
    if len(parts) < 3 or not all(parts):
        return None
    return '_'.join(parts[:-2]), parts[-2], parts[-1]


def _real(name: str) -> bool:
    return name.strip().lower() not in NOT_CONTROLLERS


def controller_swaps(time_s: np.ndarray, controller: np.ndarray,
                     step: Optional[np.ndarray] = None) -> List[Dict[str, Any]]:
    """Changes of the applied controller along a run: [{at_time_s, at_step, from, to, source}].

    ShipState k names the source whose command was applied in the step k-1 -> k, so the swap
    is at the step where the new controller's first command was applied: k-1, at its time
    (the previous sample's). The scenario runner's run.yaml and the demo report the same.
    """
    swaps = []
    current, prev_k = None, None
    for k, (t, name) in enumerate(zip(time_s, controller)):
        name = str(name)
        if _real(name):
            if current is not None and name != current:
                at = prev_k if prev_k is not None else k
                swap = {'at_time_s': float(time_s[at]), 'from': current, 'to': name,
                        'source': 'ShipState.controller'}
                if step is not None:
                    swap['at_step'] = int(step[at])
                swaps.append(swap)
            current = name
        prev_k = k
    return swaps


def _dominant_controller(controller: np.ndarray) -> Optional[str]:
    names = [str(c) for c in controller if _real(str(c))]
    if not names:
        return None
    values, counts = np.unique(names, return_counts=True)
    return str(values[int(np.argmax(counts))])


# --- one run ---------------------------------------------------------------------------------
def finish_step(data, controller: str) -> Optional[int]:
    """First state step at which ``controller``'s recorded status says finished, or None."""
    series = data.status.get(STATUS_TOPIC_OF.get(controller, ''))
    if series is None:
        return None
    finished = np.asarray(series.finished, dtype=bool)
    return int(np.asarray(series.step)[finished][0]) if finished.any() else None


def clean_samples(data) -> Tuple[np.ndarray, List[str]]:
    """Indices of the usable ship states of a recording, and notes on what was left out.

    The last run after a reset, strictly increasing simulation time (the metrics need it),
    and nothing after the step where the obeyed controller said it finished (the graph keeps
    stepping for a moment until the runner stops it; the in-process run stops there too).
    """
    state, notes = data.state, []
    keep = np.arange(len(state.time_s))
    if data.resets:
        keep = keep[data.resets[-1]:]
        notes.append(f'simulation restarted {len(data.resets)} time(s); the last part is used')
    t_keep = state.time_s[keep]
    mono = np.concatenate(([True], np.diff(t_keep) > 0.0))
    if not mono.all():
        notes.append(f'{int((~mono).sum())} samples with a repeated time stamp dropped')
    keep = keep[mono]
    end_step = finish_step(data, str(state.controller[keep][-1]) if len(keep) else '')
    if end_step is not None:
        cut = keep[state.step[keep] <= end_step]
        if len(cut) < len(keep):
            notes.append(f'cut at step {end_step}, where the controller reported the path '
                         f'finished ({len(keep) - len(cut)} later samples left out)')
        keep = cut
    return keep, notes


def planned_path(data, sidecar: Dict[str, Any], bag: Path) -> Tuple[Any, Any, str, List[str]]:
    """(start_L, waypoints_L, name, notes): the recording's /kcs/path, else the sidecar's scenario."""
    if data.path is not None:
        return data.path.start_L, data.path.waypoints_L, data.path.name, []
    if sidecar.get('scenario'):
        from kcs_guidance.paths import load_scenario

        sc = load_scenario(str(sidecar['scenario']))
        return sc.start_xy_L, sc.waypoints_L, sc.name, \
            [f"no /kcs/path in the bag: waypoints of scenario '{sc.name}'"]
    raise CompareError(f'{bag}: no /kcs/path recorded and no scenario in a run.yaml')


def path_label_of(name: str) -> str:
    """The path label of a scenario name: 'ellipse_calm' -> 'ellipse' (the wind is its own)."""
    for suffix in ('_calm', '_wind'):
        if name.endswith(suffix):
            return name[: -len(suffix)]
    return name


def controller_sequence(swaps: Sequence[Dict[str, Any]], controller: np.ndarray) -> Optional[str]:
    """'pd->ddpg' for a run with swaps, else the one controller obeyed (None if none was)."""
    if swaps:
        return '->'.join([swaps[0]['from']] + [s['to'] for s in swaps])
    return _dominant_controller(controller)


def run_labels(bag: Path, sidecar: Dict[str, Any], sidecar_name: str, state, keep: np.ndarray,
               path_name: str, swaps) -> Tuple[str, str, str, str]:
    """(path, wind, controller, source): every label from one source, in this order.

    1. the run.yaml sidecar (written by the scenario runner), when it has all three;
    2. the folder name ``<path>_<wind>_<controller>``;
    3. the recording itself: the planned path's name (less a _calm/_wind suffix), wind if
       any state carried wind, the controllers obeyed ('pd->ddpg' for a swap run).
    A run whose recording shows a swap is labelled with the swap whatever the source says.
    """
    parsed = parse_run_name(bag.name)
    recorded = controller_sequence(swaps, state.controller[keep])
    if sidecar and {'path', 'wind', 'controller'} <= set(sidecar):
        labels = (str(sidecar['path']), str(sidecar['wind']), str(sidecar['controller']),
                  sidecar_name)
    elif parsed is not None:
        labels = parsed + ('folder name',)
    else:
        wind = 'wind' if np.any(state.wind_speed_mps[keep] > 0.0) else 'calm'
        labels = (path_label_of(str(path_name) or bag.name), wind, recorded or 'unknown',
                  'recording')
    if swaps and '->' not in labels[2]:
        labels = labels[:2] + (recorded, labels[3] + ' (swap from the recording)')
    return labels


def run_swaps(state, keep: np.ndarray, sidecar: Dict[str, Any],
              sidecar_name: str) -> List[Dict[str, Any]]:
    """The controller swaps of the recording (else the sidecar's, as a fallback)."""
    swaps = controller_swaps(state.time_s[keep], state.controller[keep], state.step[keep])
    side = sidecar.get('swap')
    if not swaps and isinstance(side, dict) and 'at_time_s' in side:
        swaps = [{'at_time_s': float(side['at_time_s']), 'from': str(side.get('from', '?')),
                  'to': str(side.get('to', '?')), 'source': sidecar_name}]
    return swaps


def analyse_run(bag: Path) -> Run:
    """Read ``bag`` and compute its metrics; CompareError/BagError naming the file if unusable."""
    data = bag_io.read_run(bag)
    sidecar, sidecar_path = load_sidecar(bag)
    sidecar_name = sidecar_path.name if sidecar_path is not None else ''
    keep, notes = clean_samples(data)
    if len(keep) < 2:
        raise CompareError(f'{bag}: only {len(keep)} usable ship state sample(s)')
    start_L, wp_L, path_name, path_notes = planned_path(data, sidecar, bag)
    state = data.state
    swaps = run_swaps(state, keep, sidecar, sidecar_name)
    path_label, wind, ctrl, labels_from = run_labels(bag, sidecar, sidecar_name, state, keep,
                                                     path_name, swaps)
    t, x, y = state.time_s[keep], state.x_L[keep], state.y_L[keep]
    rudder = state.rudder_angle_rad[keep]
    poly = polyline_L(start_L, wp_L)
    cte = path_cross_track_error_L(np.column_stack((x, y)), poly)
    signed = path_cross_track_error_L(np.column_stack((x, y)), poly, signed=True)
    heading_error = np.degrees(path_heading_error_rad(np.column_stack((x, y)),
                                                      state.heading_rad[keep], poly))
    metrics = compute_metrics(t, x, y, rudder, wp_L, start_xy_L=start_L, cte_L=cte)
    completed = bool(sidecar['completed']) if 'completed' in sidecar \
        else bool(metrics['completed'])
    return Run(name=bag.name, bag=bag, path=path_label, wind=wind, controller=ctrl,
               labels_from=labels_from, sidecar=sidecar, time_s=t, x_L=x, y_L=y,
               rudder_deg=np.degrees(rudder), cte_L=cte, start_L=np.asarray(start_L),
               waypoints_L=np.asarray(wp_L), metrics=metrics, completed=completed,
               swaps=swaps, notes=notes + path_notes, cte_signed_L=signed,
               heading_error_deg=heading_error,
               disturbances=recorded_disturbances(state, keep))


def recorded_disturbances(state, keep: np.ndarray) -> Dict[str, Tuple[float, float]]:
    """Mean wind and current of the kept samples, where the recording has them non-zero.

    {'wind': (speed m/s, direction it comes FROM rad), 'current': (speed m/s, direction it
    flows TO rad)}, NED; vector means over the samples where it is non-zero, so that a gusty
    or turning wind averages right. The
    current is read where the ShipState series carries ``current_speed_mps`` and
    ``current_to_rad``.
    """
    out: Dict[str, Tuple[float, float]] = {}
    for key, speed_name, dir_name in (('wind', 'wind_speed_mps', 'wind_from_rad'),
                                      ('current', 'current_speed_mps', 'current_to_rad')):
        speed, direction = getattr(state, speed_name, None), getattr(state, dir_name, None)
        if speed is None or direction is None or len(keep) == 0:
            continue
        sp, di = np.asarray(speed, dtype=float)[keep], np.asarray(direction, dtype=float)[keep]
        on = np.abs(sp) > 0.0          # state 0 carries none: nothing applied before it
        if not np.any(on):
            continue
        north = float(np.mean(sp[on] * np.cos(di[on])))
        east = float(np.mean(sp[on] * np.sin(di[on])))
        out[key] = (math.hypot(north, east), math.atan2(east, north))
    return out


# --- comparison -----------------------------------------------------------------------------
def relative_difference_pct(baseline, challenger) -> Optional[float]:
    """(challenger - baseline) / |baseline| in % (None when undefined)."""
    b, c = _finite_or_none(baseline), _finite_or_none(challenger)
    if b is None or c is None or b == 0.0:
        return None
    return 100.0 * (c - b) / abs(b)


def group_cases(runs: Sequence[Run]) -> Dict[Tuple[str, str], List[Run]]:
    """Runs by case (path, wind), in order of appearance."""
    cases: Dict[Tuple[str, str], List[Run]] = {}
    for run in runs:
        cases.setdefault(run.case, []).append(run)
    return cases


def comparison(case_runs: Sequence[Run]) -> Optional[Dict[str, Any]]:
    """PD-ILOS vs DDPG of one case (the first run of each), None without both."""
    pd = next((r for r in case_runs if r.controller == BASELINE), None)
    ddpg = next((r for r in case_runs if r.controller == CHALLENGER), None)
    if pd is None or ddpg is None:
        return None
    return {
        'path': pd.path, 'wind': pd.wind, 'pd_bag': str(pd.bag), 'ddpg_bag': str(ddpg.bag),
        'relative_difference_pct': {key: relative_difference_pct(pd.metrics[key],
                                                                 ddpg.metrics[key])
                                    for key, _, _ in METRIC_ROWS},
    }


def _fmt(fmt: str, value) -> str:
    v = _finite_or_none(value)
    return 'n/a' if v is None else fmt.format(v)


def _pct(value: Optional[float]) -> str:
    return 'n/a' if value is None else f'{value:+.1f} %'


def case_table(case_runs: Sequence[Run]) -> Optional[str]:
    """Markdown table PD-ILOS vs DDPG of one case (None without both controllers)."""
    comp = comparison(case_runs)
    if comp is None:
        return None
    pd = next(r for r in case_runs if r.controller == BASELINE)
    ddpg = next(r for r in case_runs if r.controller == CHALLENGER)
    lines = ['| metric | PD-ILOS | DDPG | DDPG vs PD |', '|---|---:|---:|---:|']
    for key, label, fmt in METRIC_ROWS:
        lines.append(f'| {label} | {_fmt(fmt, pd.metrics[key])} | {_fmt(fmt, ddpg.metrics[key])}'
                     f' | {_pct(comp["relative_difference_pct"][key])} |')
    lines.append(f'| completed | {"yes" if pd.completed else "no"} | '
                 f'{"yes" if ddpg.completed else "no"} | |')
    return '\n'.join(lines)


def runs_table(runs: Sequence[Run]) -> str:
    """Markdown table of every run."""
    head = ['run', 'path', 'wind', 'controller'] + [label for _, label, _ in METRIC_ROWS] + \
        ['completed', 'real-time factor']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * 4 + '---:|' * (len(head) - 4)]
    for r in runs:
        rtf = _fmt('{:.1f}', r.sidecar.get('real_time_factor'))
        cells = [r.name, r.path, r.wind, controller_label(r.controller)] + \
            [_fmt(fmt, r.metrics[key]) for key, _, fmt in METRIC_ROWS] + \
            ['yes' if r.completed else 'no', rtf]
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


# --- figures --------------------------------------------------------------------------------
def _color(run: Run, others: Dict[str, str]) -> str:
    if run.controller in _COLORS:
        return _COLORS[run.controller]
    if run.controller not in others:
        others[run.controller] = _OTHER_COLORS[len(others) % len(_OTHER_COLORS)]
    return others[run.controller]


def controller_label(name: str) -> str:
    """Display name: 'pd' -> 'PD-ILOS', 'pd->ddpg' -> 'PD-ILOS -> DDPG'."""
    return ' -> '.join(CONTROLLER_LABELS.get(part, part) for part in name.split('->'))


def _swap_note(swap: Dict[str, Any]) -> str:
    return f"swap {controller_label(swap['from'])} \u2192 {controller_label(swap['to'])}"


def swap_text(swap: Dict[str, Any]) -> str:
    """'PD-ILOS -> DDPG at step 125, t = 698.5 s' (the step is absent for a sidecar's swap)."""
    where = f"step {swap['at_step']}, " if 'at_step' in swap else ''
    return (f"{controller_label(swap['from'])} -> {controller_label(swap['to'])} at "
            f"{where}t = {swap['at_time_s']:.1f} s")


def _label(run: Run, case_runs: Sequence[Run]) -> str:
    label = controller_label(run.controller)
    if sum(r.controller == run.controller for r in case_runs) > 1:
        label += f' ({run.name})'
    return label


def plot_case(case: Tuple[str, str], case_runs: Sequence[Run], out_dir: Path) -> List[str]:
    """Write the trajectory and time-series figures of one case; return their file names."""
    import matplotlib
    matplotlib.use('Agg')

    stem = re.sub(r'[^A-Za-z0-9_.-]+', '-', f'{case[0]}_{case[1]}')
    others: Dict[str, str] = {}
    traj = _plot_trajectories(case, case_runs, out_dir, stem, others)
    series = _plot_series(case, case_runs, out_dir, stem, others)
    return [traj, series]


#: Candidate places (x0, y0, width, height; axes fraction) of the zoomed inset, and of the
#: wind and current arrows (the corners).
_BOXES = tuple((x0, y0, size, size) for size in (0.36, 0.31, 0.26)
               for x0 in (0.09, 0.5 - size / 2, 0.98 - size)    # room for the inset's ticks
               for y0 in (0.95 - size, 0.5 - size / 2, 0.07))
_CORNERS = ((0.02, 0.80, 0.34, 0.18), (0.64, 0.80, 0.34, 0.18), (0.02, 0.02, 0.34, 0.18),
            (0.64, 0.02, 0.34, 0.18))


def _draw_chart(ax, ref: Run, case_runs: Sequence[Run], others: Dict[str, str],
                legend: bool) -> None:
    """Planned path, waypoint circles, start and every track (chart view: east right)."""
    from matplotlib.patches import Circle

    poly = polyline_L(ref.start_L, ref.waypoints_L)
    ax.plot(poly[:, 1], poly[:, 0], '--', color='0.45', lw=1.2,
            label='planned path' if legend else None)
    for xw, yw in ref.waypoints_L:
        ax.add_patch(Circle((yw, xw), REACH_TOLERANCE_L, fill=False, color='0.6', lw=0.6))
    ax.plot(ref.waypoints_L[:, 1], ref.waypoints_L[:, 0], 'o', color='0.3', ms=4,
            label='waypoints (0.5 L circles)' if legend else None)
    ax.plot([ref.start_L[1]], [ref.start_L[0]], marker='*', color='k', ms=13, ls='none',
            label='start' if legend else None)
    for run in case_runs:
        ax.plot(run.y_L, run.x_L, '-', color=_color(run, others), lw=1.6,
                label=_label(run, case_runs) if legend else None)


def _direction_arrows(ax, run: Run, color: str, count: int = 6) -> None:
    """Arrow heads along a track, evenly spaced in distance, pointing the way the ship went."""
    step = np.hypot(np.diff(run.x_L), np.diff(run.y_L))
    if len(step) < 2 or step.sum() <= 0.0:
        return
    along = np.concatenate(([0.0], np.cumsum(step)))
    for frac in (np.arange(count) + 0.5) / count:
        i = int(min(np.searchsorted(along, frac * along[-1]), len(step) - 1))
        ax.annotate('', xy=(run.y_L[i + 1], run.x_L[i + 1]), xytext=(run.y_L[i], run.x_L[i]),
                    arrowprops=dict(arrowstyle='-|>', color=color, lw=0.0, mutation_scale=16))


def _free_boxes(ax, points_yx: np.ndarray, boxes=_BOXES) -> List[Tuple[float, ...]]:
    """The candidate boxes, emptiest first (fewest plotted points inside, in axes fraction)."""
    ax.apply_aspect()
    frac = ax.transAxes.inverted().transform(ax.transData.transform(points_yx))

    def filled(box):
        x0, y0, w, h = box
        inside = ((frac[:, 0] > x0 - 0.02) & (frac[:, 0] < x0 + w + 0.02)
                  & (frac[:, 1] > y0 - 0.02) & (frac[:, 1] < y0 + h + 0.02))
        return int(inside.sum())
    return sorted(boxes, key=lambda box: (filled(box), -box[2] * box[3]))   # then the larger


def _overlap(a, b) -> bool:
    """Whether two (x0, y0, width, height) boxes overlap."""
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def _zoom_window(case_runs: Sequence[Run]) -> Tuple[float, float, float]:
    """(east, north, half width) [L] of the zoom, where the tracks lie on top of each other at
    full scale: around the point where two runs' tracks are farthest apart (the middle 90 % of
    the first run, so that different end points do not count), or, for one run, where it is
    farthest from the planned path."""
    ref = case_runs[0]
    n = len(ref.x_L)
    mid = slice(n // 20, max(n - n // 20, n // 20 + 1))
    pts = np.column_stack((ref.x_L, ref.y_L))[mid]
    if len(case_runs) > 1:
        apart = np.max([path_cross_track_error_L(pts, np.column_stack((r.x_L, r.y_L)))
                        for r in case_runs[1:]], axis=0)
    else:
        apart = ref.cte_L[mid]
    k = int(np.argmax(apart))
    half = float(np.clip(4.0 * apart[k], 0.75, 3.0))
    return float(pts[k, 1]), float(pts[k, 0]), half


def _zoom_inset(ax, box, ref: Run, case_runs: Sequence[Run], others: Dict[str, str]) -> None:
    """A zoomed inset of the chart at ``box`` (axes fraction), its area marked on the chart."""
    east, north, half = _zoom_window(case_runs)
    axins = ax.inset_axes(list(box))
    _draw_chart(axins, ref, case_runs, others, legend=False)
    axins.set_xlim(east - half, east + half)
    axins.set_ylim(north - half, north + half)
    axins.set_aspect('equal', adjustable='box')
    axins.tick_params(labelsize=7)
    axins.set_title(f'zoom, {2 * half:.1f} L wide', fontsize=7, pad=2)
    axins.grid(True, lw=0.3, alpha=0.5)
    ax.indicate_inset_zoom(axins, edgecolor='0.35')


def _disturbance_arrows(ax, box, disturbances: Dict[str, Tuple[float, float]]) -> None:
    """Wind (blowing to) and current (setting to) arrows with their figures, in ``box``."""
    rows = []
    if 'wind' in disturbances:
        speed, from_rad = disturbances['wind']
        rows.append(('tab:cyan', from_rad + math.pi,
                     f'wind {speed:.1f} m/s from {math.degrees(from_rad) % 360:.0f}\u00b0'))
    if 'current' in disturbances:
        speed, to_rad = disturbances['current']
        to_rad = to_rad if speed >= 0 else to_rad + math.pi
        rows.append(('tab:brown', to_rad,
                     f'current {abs(speed):.2f} m/s to {math.degrees(to_rad) % 360:.0f}\u00b0'))
    x0, y0, w, h = box
    for n, (color, to_rad, text) in enumerate(rows):
        cx, cy = x0 + 0.05, y0 + h - 0.05 - 0.09 * n
        dx, dy = 0.035 * math.sin(to_rad), 0.035 * math.cos(to_rad)   # east right, north up
        ax.annotate('', xy=(cx + dx, cy + dy), xytext=(cx - dx, cy - dy),
                    xycoords='axes fraction',
                    arrowprops=dict(arrowstyle='-|>', color=color, lw=2.0, mutation_scale=14))
        ax.text(cx + 0.06, cy, text, transform=ax.transAxes, fontsize=8, va='center',
                bbox=dict(boxstyle='round', fc='white', ec=color, alpha=0.85))


def _plot_trajectories(case, case_runs: Sequence[Run], out_dir: Path, stem: str,
                       others: Dict[str, str]) -> str:
    """The chart-view trajectory figure of one case; returns its file name."""
    import matplotlib.pyplot as plt

    ref = case_runs[0]
    fig, ax = plt.subplots(figsize=(7.5, 7.8))
    _draw_chart(ax, ref, case_runs, others, legend=True)
    for run in case_runs:
        color = _color(run, others)
        _direction_arrows(ax, run, color)
        for swap in run.swaps:
            k = int(np.argmin(np.abs(run.time_s - swap['at_time_s'])))
            ax.plot(run.y_L[k], run.x_L[k], 'X', color=color, ms=10, mec='k')
            ax.annotate(_swap_note(swap), (run.y_L[k], run.x_L[k]),
                        textcoords='offset points', xytext=(8, 8), fontsize=8)
    ax.set_xlabel('y (east) [L]')
    ax.set_ylabel('x (north) [L]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.margins(0.12)
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.set_title(f'{case[0]}, {case[1]}: trajectories (NED, chart view)')
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.08), ncol=3, fontsize=8)
    poly = polyline_L(ref.start_L, ref.waypoints_L)
    points = np.vstack([poly[:, ::-1]] + [np.column_stack((r.y_L, r.x_L)) for r in case_runs])
    boxes = _free_boxes(ax, points)
    _zoom_inset(ax, boxes[0], ref, case_runs, others)
    if ref.disturbances:
        inset = boxes[0]
        corners = [c for c in _CORNERS if not _overlap(c, inset)] or list(_CORNERS)
        _disturbance_arrows(ax, _free_boxes(ax, points, corners)[0], ref.disturbances)
    traj = f'{stem}_trajectory.png'
    fig.savefig(out_dir / traj, dpi=120, bbox_inches='tight')
    plt.close(fig)
    return traj


def _plot_series(case, case_runs: Sequence[Run], out_dir: Path, stem: str,
                 others: Dict[str, str]) -> str:
    """Signed cross-track error, heading error to the path and rudder angle against time."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0), sharex=True)
    for run in case_runs:
        color = _color(run, others)
        label = _label(run, case_runs)
        cte = run.cte_signed_L if run.cte_signed_L is not None else run.cte_L
        axes[0].plot(run.time_s, cte, color=color, lw=1.2, label=label)
        if run.heading_error_deg is not None:
            axes[1].plot(run.time_s, run.heading_error_deg, color=color, lw=1.0, label=label)
        axes[2].plot(run.time_s, run.rudder_deg, color=color, lw=1.0, label=label)
        for swap in run.swaps:
            for ax in axes:
                ax.axvline(swap['at_time_s'], color=color, ls=':', lw=1.2)
            axes[0].annotate(_swap_note(swap), (swap['at_time_s'], 1.0),
                             xycoords=('data', 'axes fraction'), xytext=(3, -12),
                             textcoords='offset points', fontsize=8)
    for ax in axes[:2]:
        ax.axhline(0.0, color='0.4', lw=0.7)
    axes[0].set_ylabel('cross-track error [L]\n(+ = starboard of path)')
    axes[1].set_ylabel('heading error [deg]\n(\u03c8 - path course)')
    axes[2].set_ylabel('rudder angle \u03b4 [deg]')
    axes[2].set_xlabel('simulation time [s]')
    for ax in axes:
        ax.grid(True, lw=0.4, alpha=0.6)
    axes[0].legend(loc='best', fontsize=8)
    axes[0].set_title(f'{case[0]}, {case[1]}: signed cross-track error, heading error to '
                      'the path, rudder')
    fig.tight_layout()
    series = f'{stem}_timeseries.png'
    fig.savefig(out_dir / series, dpi=120)
    plt.close(fig)
    return series


# --- report ---------------------------------------------------------------------------------
def write_outputs(runs: Sequence[Run], skipped: Sequence[str], out_dir: Path) -> str:
    """Figures, report.md and summary.json into ``out_dir``; returns the text printed."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = group_cases(runs)
    figures = {case: plot_case(case, case_runs, out_dir) for case, case_runs in cases.items()}
    comparisons = [c for c in (comparison(r) for r in cases.values()) if c is not None]
    summary = {'cases': [r.summary() for r in runs], 'comparisons': comparisons}
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')

    printed = []
    md = ['# PD-ILOS vs DDPG: comparison of recorded runs', '',
          f'{len(runs)} recording(s), {len(cases)} case(s). Metrics (kcs_guidance.metrics) on '
          'the recorded ship state (/kcs/state, simulation time) against the planned path of '
          'each recording (/kcs/path: the polyline start -> waypoints). Cross-track error = '
          'distance to that polyline [L = 230 m]; rudder = the actual rudder angle; '
          f'completed = every waypoint reached within {REACH_TOLERANCE_L} L in order (or the '
          "run.yaml's verdict). Relative difference = (DDPG - PD) / |PD|.", '']
    for case, case_runs in cases.items():
        title = f'{case[0]}, {case[1]}'
        md += [f'## {title}', '']
        table = case_table(case_runs)
        if table is None:
            present = ', '.join(sorted({r.controller for r in case_runs}))
            md += [f'No PD-ILOS / DDPG pair for this case (runs: {present}).', '']
        else:
            md += [table, '']
            printed += [f'{title}:', table, '']
        for run in case_runs:
            for swap in run.swaps:
                md.append(f'- controller swap in `{run.name}`: {swap_text(swap)} '
                          f"(from {swap['source']})")
            for note in run.notes:
                md.append(f'- `{run.name}`: {note}')
        md += [''] + [f'![{title}: {f}]({f})' for f in figures[case]] + ['']
    md += ['## All runs', '', runs_table(runs), '']
    md += ['Labels from: ' + ', '.join(f'`{r.name}`: {r.labels_from}' for r in runs), '']
    if skipped:
        md += ['## Skipped', ''] + [f'- {s}' for s in skipped] + ['']
    md += ['Figures: trajectories in the NED plane drawn as a chart (y east to the right, '
           'x north up, equal aspect, in ship lengths L); circles: the 0.5 L success region '
           'of each waypoint; star: the start; arrow heads: the direction of travel; X: a '
           'controller swap; the inset zooms in where the tracks lie farthest from the path '
           '(its area framed on the chart); the wind (blowing to) and current (setting to) '
           'arrows give their recorded mean. Time series: the cross-track error signed (+ = '
           'ship to starboard of the planned path), the heading relative to the course of the '
           'nearest path segment, the rudder angle.', '']
    (out_dir / 'report.md').write_text('\n'.join(md))
    printed += ['All runs:', runs_table(runs)]
    if skipped:
        printed += ['', 'Skipped:'] + [f'  {s}' for s in skipped]
    return '\n'.join(printed)


def compare_runs(runs_dir: Path, out_dir: Path) -> Tuple[List[Run], List[str], str]:
    """Analyse every recording under ``runs_dir`` and write the outputs; CompareError if none."""
    if not runs_dir.is_dir():
        raise CompareError(f'{runs_dir}: no such folder')
    runs, skipped = [], []
    for bag in find_bags(runs_dir, exclude=[out_dir]):
        try:
            runs.append(analyse_run(bag))
        except (bag_io.BagError, CompareError, ValueError) as exc:
            skipped.append(str(exc))
    if not runs:
        why = ('; '.join(skipped)) if skipped else 'no rosbag2 folders found'
        raise CompareError(f'{runs_dir}: nothing to compare ({why})')
    text = write_outputs(runs, skipped, out_dir)
    return runs, skipped, text


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='compare', description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', required=True, type=Path,
                        help='folder holding the recordings (rosbag2 folders)')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder for report.md, summary.json and figures '
                             '(default: <runs>/report)')
    args = parser.parse_args(argv)
    out = args.out if args.out is not None else args.runs / 'report'
    try:
        runs, skipped, text = compare_runs(args.runs, out)
    except CompareError as exc:
        print(f'compare: {exc}', file=sys.stderr)
        return 2
    print(text)
    for s in skipped:
        print(f'compare: skipped {s}', file=sys.stderr)
    print(f"\nwrote {out / 'report.md'}, {out / 'summary.json'} and the figures")
    return 0


if __name__ == '__main__':
    sys.exit(main())
