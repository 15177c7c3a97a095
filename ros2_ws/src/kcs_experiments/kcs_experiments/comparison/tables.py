"""Markdown of the comparison: the per-case table PD-ILOS vs DDPG, the table of every run, the
controllers' display names, and the report's text around them."""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

from kcs_guidance.metrics import REACH_TOLERANCE_L

from .analysis import BASELINE, CHALLENGER, comparison
from .loading import METRIC_ROWS, Run, finite_or_none

CONTROLLER_LABELS = {'pd': 'PD-ILOS', 'ddpg': 'DDPG'}


def _fmt(fmt: str, value) -> str:
    v = finite_or_none(value)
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


def controller_label(name: str) -> str:
    """Display name: 'pd' -> 'PD-ILOS', 'pd->ddpg' -> 'PD-ILOS -> DDPG'."""
    return ' -> '.join(CONTROLLER_LABELS.get(part, part) for part in name.split('->'))


def swap_note(swap: Dict[str, Any]) -> str:
    return f"swap {controller_label(swap['from'])} \u2192 {controller_label(swap['to'])}"


def swap_text(swap: Dict[str, Any]) -> str:
    """'PD-ILOS -> DDPG at step 125, t = 698.5 s' (the step is absent for a sidecar's swap)."""
    where = f"step {swap['at_step']}, " if 'at_step' in swap else ''
    return (f"{controller_label(swap['from'])} -> {controller_label(swap['to'])} at "
            f"{where}t = {swap['at_time_s']:.1f} s")


_INTRO = ('the recorded ship state (/kcs/state, simulation time) against the planned path of '
          'each recording (/kcs/path: the polyline start -> waypoints). Cross-track error = '
          'distance to that polyline [L = 230 m]; rudder = the actual rudder angle; '
          'completed = every waypoint reached within {tol} L in order (or the '
          "run.yaml's verdict). Relative difference = (DDPG - PD) / |PD|.")
_FIGURE_NOTE = (
    'Figures: trajectories in the NED plane drawn as a chart (y east to the right, '
    'x north up, equal aspect, in ship lengths L); circles: the 0.5 L success region '
    'of each waypoint; star: the start; arrow heads: the direction of travel; X: a '
    'controller swap; a run with a swap is dashed, so that the run it shares its first part '
    'with shows through; the inset zooms in where the tracks lie farthest from the path '
    '(its area framed on the chart); the wind (blowing to) and current (setting to) '
    'arrows give their recorded mean. Time series: the cross-track error signed (+ = '
    'ship to starboard of the planned path), the heading relative to the course of the '
    'nearest path segment, the rudder angle.')


def _case_section(case: Tuple[str, str], case_runs: Sequence[Run],
                  figures: Sequence[str]) -> Tuple[List[str], List[str]]:
    """(report lines, printed lines) of one case: its table, swaps, notes and figures."""
    title = f'{case[0]}, {case[1]}'
    md, printed = [f'## {title}', ''], []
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
    md += [''] + [f'![{title}: {f}]({f})' for f in figures] + ['']
    return md, printed


def report_texts(runs: Sequence[Run], cases: Dict[Tuple[str, str], List[Run]],
                 figures: Dict[Tuple[str, str], List[str]],
                 skipped: Sequence[str]) -> Tuple[str, str]:
    """(report.md, the text printed): the per-case tables, every run, what was skipped."""
    printed: List[str] = []
    md = ['# PD-ILOS vs DDPG: comparison of recorded runs', '',
          f'{len(runs)} recording(s), {len(cases)} case(s). Metrics (kcs_guidance.metrics) on '
          + _INTRO.format(tol=REACH_TOLERANCE_L), '']
    for case, case_runs in cases.items():
        case_md, case_printed = _case_section(case, case_runs, figures[case])
        md += case_md
        printed += case_printed
    md += ['## All runs', '', runs_table(runs), '']
    md += ['Labels from: ' + ', '.join(f'`{r.name}`: {r.labels_from}' for r in runs), '']
    if skipped:
        md += ['## Skipped', ''] + [f'- {s}' for s in skipped] + ['']
    md += [_FIGURE_NOTE, '']
    printed += ['All runs:', runs_table(runs)]
    if skipped:
        printed += ['', 'Skipped:'] + [f'  {s}' for s in skipped]
    return '\n'.join(md), '\n'.join(printed)
