"""Loading recorded runs for the comparison: find the recordings, read their labels, cut the
usable samples and compute each run's metrics (`kcs_guidance.metrics`) against its planned path.

A recording is a rosbag2 folder (metadata.yaml); its labels (path, wind, controller) come from
a ``run.yaml`` sidecar, else the folder name ``<path>_<wind>_<controller>``, else the recording.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import yaml

from kcs_common.messages import STATUS_TOPIC_OF  # the one map: source -> status topic
from kcs_guidance.metrics import (REACH_TOLERANCE_L, compute_metrics,
                                  path_cross_track_error_L, path_heading_error_rad)
from kcs_guidance.paths import polyline_L
from kcs_recording import bag_io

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
            out[key] = finite_or_none(self.metrics[key])
        out['completed'] = bool(self.completed)
        out['time_to_last_waypoint_s'] = finite_or_none(self.metrics['time_to_last_waypoint_s'])
        if 'real_time_factor' in self.sidecar:
            out['real_time_factor'] = finite_or_none(self.sidecar['real_time_factor'])
        out['waypoints_reached'] = int(self.metrics['waypoints_reached'])
        out['n_waypoints'] = int(self.metrics['n_waypoints'])
        out['n_samples'] = int(self.metrics['n_samples'])
        out['labels_from'] = self.labels_from
        if self.swaps:
            out['swaps'] = self.swaps
        return out


def finite_or_none(value) -> Optional[float]:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _walk_folders(root: Path):
    """Every folder under ``root`` (itself included), following symbolic links, each once."""
    import os

    seen = set()
    for folder, _, _ in os.walk(root, followlinks=True):
        real = os.path.realpath(folder)
        if real in seen:
            continue                    # a link back up the tree, or two links to one folder
        seen.add(real)
        yield Path(real)


def find_bags(runs_dir: Path, exclude: Sequence[Path] = ()) -> List[Path]:
    """Folders under ``runs_dir`` (itself included, symbolic links followed) that hold a
    recording, sorted.

    A recording is a folder with metadata.yaml, or with an .mcap file (an unfinished one,
    reported later as such).
    """
    excluded = [p.resolve() for p in exclude]
    found = set()
    for folder in _walk_folders(runs_dir):
        if any(folder == e or e in folder.parents for e in excluded):
            continue
        if (folder / 'metadata.yaml').is_file() or any(folder.glob('*.mcap')):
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
def finish_step(data, controller: str, since_bag_s: float = -math.inf) -> Optional[int]:
    """First state step at which ``controller``'s recorded status says finished, or None;
    only statuses logged from bag time ``since_bag_s`` on (the last run's: a recorder started
    late also gets the publishers' history, which may hold a run finished before a reset)."""
    series = data.status.get(STATUS_TOPIC_OF.get(controller, ''))
    if series is None:
        return None
    finished = np.asarray(series.finished, dtype=bool) & \
        (np.asarray(series.bag_time_s) >= since_bag_s)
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
    since_bag_s = float(state.bag_time_s[keep[0]]) if len(keep) else -math.inf
    end_step = finish_step(data, str(state.controller[keep][-1]) if len(keep) else '',
                           since_bag_s)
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


def completion_notes(data, controller: np.ndarray, metrics: Dict[str, Any]) -> List[str]:
    """Why a run whose controller reported the path finished is not 'completed' here.

    The controllers switch legs on their own circles of acceptance (ILOS: about 2 L) and say
    "finished" by their rule; 'completed' here is the comparison's one rule for every
    controller: each waypoint passed within REACH_TOLERANCE_L, in order.
    """
    obeyed = _dominant_controller(controller)
    if metrics['completed'] or obeyed is None or finish_step(data, obeyed) is None:
        return []
    return [f"{obeyed} reported the path finished (its own switching rule), but "
            f"{int(metrics['waypoints_reached'])} of {int(metrics['n_waypoints'])} waypoints "
            f"were passed within {REACH_TOLERANCE_L} L, the rule of 'completed' here"]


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
    notes += completion_notes(data, state.controller[keep], metrics)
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
