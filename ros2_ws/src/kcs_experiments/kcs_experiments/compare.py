"""`ros2 run kcs_experiments compare`: PD-ILOS vs DDPG from recordings only.

    ros2 run kcs_experiments compare --runs runs/ --out runs/report
    ros2 run kcs_experiments compare --runs runs/demo_a runs/my_run --out runs/report
    python -m kcs_experiments.compare --runs runs/ --out runs/report

Reads every rosbag2 recording (a folder with metadata.yaml) under the ``--runs`` folders
(symbolic links followed), takes its labels (path, wind, controller) from a ``run.yaml``
sidecar inside the bag folder or beside it (``<bag>.yaml``; written by the scenario runner) or
else from the folder name ``<path>_<wind>_<controller>`` (``ellipse_calm_pd``,
``quadrant_1_calm_ddpg``), and computes the metrics of `kcs_guidance.metrics` on the recorded
ship state against the planned path of the recording (/kcs/path: the polyline start ->
waypoints). Writes into ``--out``:

- ``report.md``: per case (path, wind) the table PD-ILOS vs DDPG with the relative difference
  (DDPG vs PD, in %), the table of every run, the controller swaps, the figures;
- ``summary.json``: ``{"cases": [{path, wind, controller, bag, rms_cte_L, max_cte_L,
  mean_abs_rudder_deg, rudder_rate_rms_deg_s, time_s, completed, ...}], "comparisons": [...]}``;
- per case ``<path>_<wind>_trajectory.png`` (chart view, waypoints with their 0.5 L circles,
  a zoomed inset, the recorded wind and current) and ``<path>_<wind>_timeseries.png``.

The parts are in `kcs_experiments.comparison`: loading, analysis, tables, figures. A controller
swap (the ShipState.controller field changing along the run, else the sidecar's
``swap: {at_time_s, from, to}``) is marked on the figures and listed in the report. The table
is printed too. Exit codes: 0 done, 2 nothing to compare or a bad argument.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from kcs_recording import bag_io

from kcs_experiments.comparison.analysis import comparison, group_cases
from kcs_experiments.comparison.figures import plot_case
from kcs_experiments.comparison.loading import CompareError, Run, analyse_run, find_bags
from kcs_experiments.comparison.tables import report_texts


def write_outputs(runs: Sequence[Run], skipped: Sequence[str], out_dir: Path) -> str:
    """Figures, report.md and summary.json into ``out_dir``; returns the text printed."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = group_cases(runs)
    figures = {case: plot_case(case, case_runs, out_dir) for case, case_runs in cases.items()}
    comparisons = [c for c in (comparison(r) for r in cases.values()) if c is not None]
    summary = {'cases': [r.summary() for r in runs], 'comparisons': comparisons}
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    report, printed = report_texts(runs, cases, figures, skipped)
    (out_dir / 'report.md').write_text(report)
    return printed


def compare_runs(runs_dirs: Sequence[Path], out_dir: Path) -> Tuple[List[Run], List[str], str]:
    """Analyse every recording under the ``runs_dirs`` and write the outputs; CompareError if
    a folder is missing or none holds a usable recording. A recording reached twice (two
    folders, or a link) counts once."""
    runs_dirs = [Path(d) for d in runs_dirs]
    for runs_dir in runs_dirs:
        if not runs_dir.is_dir():
            raise CompareError(f'{runs_dir}: no such folder')
    bags = sorted({bag for d in runs_dirs for bag in find_bags(d, exclude=[out_dir])})
    runs, skipped = [], []
    for bag in bags:
        try:
            runs.append(analyse_run(bag))
        except (bag_io.BagError, CompareError, ValueError) as exc:
            skipped.append(str(exc))
    if not runs:
        why = ('; '.join(skipped)) if skipped else 'no rosbag2 folders found'
        where = ', '.join(str(d) for d in runs_dirs)
        raise CompareError(f'{where}: nothing to compare ({why})')
    text = write_outputs(runs, skipped, out_dir)
    return runs, skipped, text


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='compare', description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', required=True, type=Path, nargs='+', metavar='FOLDER',
                        help='one or more folders holding the recordings (rosbag2 folders; '
                             'symbolic links followed)')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder for report.md, summary.json and figures '
                             '(default: <runs>/report; needed with several --runs folders)')
    args = parser.parse_args(argv)
    if args.out is None and len(args.runs) > 1:
        print('compare: --out is needed with several --runs folders', file=sys.stderr)
        return 2
    out = args.out if args.out is not None else args.runs[0] / 'report'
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
