"""Figures of one case: the chart-view trajectories (the paper's Fig. 3-7 style, with a zoomed
inset and the recorded wind and current) and the time series of error and rudder."""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

import numpy as np

from kcs_guidance.metrics import REACH_TOLERANCE_L, path_cross_track_error_L
from kcs_guidance.paths import polyline_L

from .loading import Run
from .tables import controller_label, swap_note

_COLORS = {'pd': 'tab:blue', 'ddpg': 'tab:red'}
_OTHER_COLORS = ('tab:green', 'tab:purple', 'tab:orange', 'tab:brown', 'tab:olive')



def _color(run: Run, others: Dict[str, str]) -> str:
    if run.controller in _COLORS:
        return _COLORS[run.controller]
    if run.controller not in others:
        others[run.controller] = _OTHER_COLORS[len(others) % len(_OTHER_COLORS)]
    return others[run.controller]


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
        ax.plot(run.y_L, run.x_L, color=_color(run, others), lw=1.6, ls=_line_style(run),
                label=_label(run, case_runs) if legend else None)


def _line_style(run: Run):
    """Dashed for a run with a controller swap: until its swap it runs on the track of the
    run of its first controller (the same commands), which shows through the gaps."""
    return (0, (5, 3)) if run.swaps else '-'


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


def _zoom_inset(ax, box, ref: Run, case_runs: Sequence[Run], others: Dict[str, str]) -> list:
    """A zoomed inset of the chart at ``box`` (axes fraction), its area marked on the chart;
    returns the artists drawn (the inset first), so that a caller can take them away again."""
    east, north, half = _zoom_window(case_runs)
    axins = ax.inset_axes(list(box))
    _draw_chart(axins, ref, case_runs, others, legend=False)
    axins.set_xlim(east - half, east + half)
    axins.set_ylim(north - half, north + half)
    axins.set_aspect('equal', adjustable='box')
    axins.tick_params(labelsize=7)
    axins.set_title(f'zoom, {2 * half:.1f} L wide', fontsize=7, pad=2)
    axins.grid(True, lw=0.3, alpha=0.5)
    return [axins, ax.indicate_inset_zoom(axins, edgecolor='0.35')]   # one artist (mpl 3.10+)


def _disturbance_arrows(ax, box, disturbances: Dict[str, Tuple[float, float]]) -> list:
    """Wind (blowing to) and current (setting to) arrows with their figures, in ``box``;
    returns the artists drawn."""
    artists = []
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
        artists.append(ax.annotate(
            '', xy=(cx + dx, cy + dy), xytext=(cx - dx, cy - dy), xycoords='axes fraction',
            arrowprops=dict(arrowstyle='-|>', color=color, lw=2.0, mutation_scale=14)))
        artists.append(ax.text(cx + 0.06, cy, text, transform=ax.transAxes, fontsize=8,
                               va='center',
                               bbox=dict(boxstyle='round', fc='white', ec=color, alpha=0.85)))
    return artists


def _extent(artist, renderer):
    """An artist's drawn extent [display px]: a text with its box, an arrow's patch, an inset
    with its ticks and title. Boxes and arrows take their size when drawn."""
    if getattr(artist, 'arrow_patch', None) is not None:
        artist.draw(renderer)
        return artist.arrow_patch.get_window_extent(renderer)
    if hasattr(artist, 'get_bbox_patch') and artist.get_bbox_patch() is not None:
        artist.draw(renderer)
        return artist.get_bbox_patch().get_window_extent(renderer)
    return artist.get_tightbbox(renderer)


def _fits(placed: list, taken: list, ax, renderer) -> bool:
    """Whether the ``placed`` artists lie inside the axes and clear of the ``taken`` extents."""
    inside = ax.get_window_extent(renderer)
    for artist in placed:
        box = _extent(artist, renderer)
        if not (inside.x0 <= box.x0 and box.x1 <= inside.x1
                and inside.y0 <= box.y0 and box.y1 <= inside.y1):
            return False
        if any(box.overlaps(other) for other in taken):
            return False
    return True


def _inset_and_disturbances(ax, points: np.ndarray, ref: Run, case_runs: Sequence[Run],
                            others: Dict[str, str]) -> None:
    """The zoomed inset where the chart is emptiest, and the wind and current arrows in a
    corner where neither covers the other, measured as drawn (the inset's tick labels and
    title, the arrows' text boxes): the first such pair, in order of emptiness."""
    boxes = _free_boxes(ax, points)
    if not ref.disturbances:
        _zoom_inset(ax, boxes[0], ref, case_runs, others)
        return
    renderer = ax.figure.canvas.get_renderer()
    corners = _free_boxes(ax, points, _CORNERS)
    for box in boxes:
        inset = _zoom_inset(ax, box, ref, case_runs, others)
        taken = [_extent(inset[0], renderer)]
        for corner in corners:
            arrows = _disturbance_arrows(ax, corner, ref.disturbances)
            if _fits(arrows, taken, ax, renderer):
                return
            for artist in arrows:
                artist.remove()
        for artist in inset:
            artist.remove()
    # Nowhere clear of each other (a crowded chart): the emptiest places, as they come.
    _zoom_inset(ax, boxes[0], ref, case_runs, others)
    _disturbance_arrows(ax, corners[0], ref.disturbances)


def _plot_trajectories(case, case_runs: Sequence[Run], out_dir: Path, stem: str,
                       others: Dict[str, str]) -> str:
    """The chart-view trajectory figure of one case, saved; returns its file name."""
    import matplotlib.pyplot as plt

    fig = trajectory_figure(case, case_runs, others)
    traj = f'{stem}_trajectory.png'
    fig.savefig(out_dir / traj, dpi=120, bbox_inches='tight')
    plt.close(fig)
    return traj


def trajectory_figure(case: Tuple[str, str], case_runs: Sequence[Run],
                      others: Dict[str, str]):
    """The chart-view trajectory figure of one case (a matplotlib Figure, open)."""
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
            ax.annotate(swap_note(swap), (run.y_L[k], run.x_L[k]),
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
    _inset_and_disturbances(ax, points, ref, case_runs, others)
    return fig


def _plot_series(case, case_runs: Sequence[Run], out_dir: Path, stem: str,
                 others: Dict[str, str]) -> str:
    """Signed cross-track error, heading error to the path and rudder angle against time."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0), sharex=True)
    for run in case_runs:
        color = _color(run, others)
        label = _label(run, case_runs)
        cte = run.cte_signed_L if run.cte_signed_L is not None else run.cte_L
        style = dict(color=color, ls=_line_style(run), label=label)
        axes[0].plot(run.time_s, cte, lw=1.2, **style)
        if run.heading_error_deg is not None:
            axes[1].plot(run.time_s, run.heading_error_deg, lw=1.0, **style)
        axes[2].plot(run.time_s, run.rudder_deg, lw=1.0, **style)
        for swap in run.swaps:
            for ax in axes:
                ax.axvline(swap['at_time_s'], color=color, ls=':', lw=1.2)
            axes[0].annotate(swap_note(swap), (swap['at_time_s'], 1.0),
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
