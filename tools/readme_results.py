"""The README's results table, filled from the generated results (docs/results/*.json).

    python tools/readme_results.py --write    # rewrite the block between the markers
    python tools/readme_results.py --check    # exit 1 when README and results disagree

The block is the lines between ``<!-- results:begin -->`` and ``<!-- results:end -->``. Each
row comes from one file written by the command that measured it (kcs_common.results: the
machine, the date and the commit are in that file); a result not generated yet is a row that
says so and names its command. Nothing in the block is typed by hand.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

ROOT = Path(__file__).resolve().parents[1]
try:
    from kcs_common.results import ResultsError, read_results
except ImportError:   # a shell without env.sh: the ground package's source is pure Python
    sys.path.insert(0, str(ROOT / 'ros2_ws' / 'src' / 'kcs_common'))
    from kcs_common.results import ResultsError, read_results
BEGIN, END = '<!-- results:begin -->', '<!-- results:end -->'
HEADER = ['| result | case | RMS cross-track error [L] | mean abs rudder [deg] | more | machine |',
          '|---|---|---|---|---|---|']
#: the benchmark condition the README shows (all conditions: docs/benchmark/benchmark.md)
BENCHMARK_CONDITION = 'calm'

Rows = List[List[str]]


def _f(value: Any, digits: int) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


#: controllers of the headline that are one configuration, not a group of seeds
HEADLINE_SINGLES = ('pd', 'pd_tuned', 'pd_wheelover', 'nmpc', 'ddpg')


def benchmark_rows(fig: Dict[str, Any]) -> Rows:
    """One row per controller group: mean RMS, mean rudder, ratio to the reference, done."""
    groups = fig['conditions'].get(BENCHMARK_CONDITION, {})
    rows = []
    for group, g in groups.items():
        if g['n_seeds'] < 3 and group not in HEADLINE_SINGLES:
            continue   # a one-seed experiment: in docs/benchmark/benchmark.md, not the headline
        seeds = f", {g['n_seeds']} seeds" if g['n_seeds'] > 1 else ''
        done = _f(g['n_completed'], 1).removesuffix('.0')
        if g.get('n_completed_v2') is not None:
            done += f" (v2: {_f(g['n_completed_v2'], 1).removesuffix('.0')})"
        more = (f"geometric-mean RMS ratio to {fig['reference']} "
                f"**{_f(g['ratio_to_reference'], 2)}**; completed {done} of {g['n_paths']}")
        rows.append([f'{group}{seeds}', _f(g['rms_cte_L'], 3), _f(g['mean_abs_rudder_deg'], 2),
                     more])
    return rows


def demo_rows(fig: Dict[str, Any]) -> Rows:
    """One row per path and wind: PD-ILOS / DDPG side by side, from the recordings."""
    by_case: Dict[tuple, Dict[str, Dict[str, Any]]] = {}
    for c in fig['cases']:
        by_case.setdefault((c['path'], c['wind']), {})[c['controller']] = c
    rows = []
    for (path, wind), ctl in by_case.items():
        pd, dl = ctl.get('pd', {}), ctl.get('ddpg', {})
        rms = f"{_f(pd.get('rms_cte_L'), 3)} / {_f(dl.get('rms_cte_L'), 3)}"
        rudder = f"{_f(pd.get('mean_abs_rudder_deg'), 2)} / {_f(dl.get('mean_abs_rudder_deg'), 2)}"
        change = ''
        if pd.get('rms_cte_L') and dl.get('rms_cte_L') is not None:
            change = f"DDPG {100.0 * (dl['rms_cte_L'] / pd['rms_cte_L'] - 1.0):+.1f} % RMS"
        rows.append([f'{path}, {wind}: PD-ILOS / DDPG', rms, rudder, change])
    if rows:
        rows[-1][3] += (f"; recorded = in-process to {fig['cross_check_max_diff_L']:.1e} L; "
                        f"policy {fig['policy']}")
    return rows


def maneuver_rows(fig: Dict[str, Any]) -> Rows:
    tc, zz = fig['turning'], fig['zigzag']
    passed = sum(c['passed'] for c in fig['imo_criteria'])
    return [['35 deg turn, starboard / port', '-', '-',
             f"advance {tc['starboard']['advance_L']:.2f} / {tc['port']['advance_L']:.2f} L, "
             f"tactical diameter {tc['starboard']['tactical_diameter_L']:.2f} / "
             f"{tc['port']['tactical_diameter_L']:.2f} L"],
            ['zig-zag 10/10 and 20/20', '-', '-',
             f"overshoots {zz['10/10']['overshoot_deg'][0]:.2f} / "
             f"{zz['10/10']['overshoot_deg'][1]:.2f} deg and "
             f"{zz['20/20']['overshoot_deg'][0]:.2f} deg; IMO MSC.137(76): {passed} of "
             f"{len(fig['imo_criteria'])} criteria pass"]]


def sim_bench_rows(fig: Dict[str, Any]) -> Rows:
    batched = fig['batched'].get('256', {})
    return [['model step vs scipy solve_ivp RK45', '-', '-',
             f"one ship {fig['single']['ratio']:.0f}x, 256 ships "
             f"{batched.get('ratio', float('nan')):.0f}x; 35 deg turn RK4 error "
             f"{fig['turn_error_L']:.1e} L"]]


def trainer_rows(fig: Dict[str, Any]) -> Rows:
    more = (f"{fig['ratio']:.1f}x Stable-Baselines3's env steps/s; the config's full run "
            f"estimated {fig['full_run_estimate_s']:.0f} s")
    ens = fig.get('ensemble')
    if ens:
        more += f"; {ens['k']} seeds at once {ens['ratio_vs_single']:.2f}x one seed's throughput"
    return [['DDPG trainer speed', '-', '-', more]]


def nmpc_rows(fig: Dict[str, Any]) -> Rows:
    """The NMPC's decision time (one thread); its tracking per path is in the file."""
    t = fig['decision_ms']
    rows = [['NMPC decision time, one thread', '-', '-',
             f"median {t['median']:.2f} ms, p99 {t['p99']:.2f} ms over {fig['decisions']} "
             f"decisions ({fig['horizon_nd']:g} L/U_des horizon); {fig['fallback_count']} "
             f"fallbacks"]]
    return rows


def soak_rows(fig: Dict[str, Any]) -> Rows:
    return [[f"{fig['runs']} recorded runs", '-', '-',
             f"{fig['not_finished']} not finished, {fig['lost_states']} states and "
             f"{fig['lost_clock_ticks']} clock ticks lost, {fig['unreadable']} unreadable; "
             f"{fig['minutes']:.1f} min"]]


#: (result name, label, command that writes it, rows of its figures), in table order
SECTIONS: List[tuple] = [
    ('benchmark', f'held-out benchmark, {BENCHMARK_CONDITION}', 'python -m training.benchmark',
     benchmark_rows),
    ('demo', 'demo, through the graph', 'make demo', demo_rows),
    ('maneuvers', 'IMO manoeuvres', 'ros2 run kcs_sim maneuvers', maneuver_rows),
    ('sim_bench', 'simulator speed', 'ros2 run kcs_sim bench', sim_bench_rows),
    ('trainer_bench', 'trainer speed', 'python -m training.speed.trainer', trainer_rows),
    ('nmpc_bench', 'NMPC speed', 'python -m kcs_nmpc.bench', nmpc_rows),
    ('soak', 'soak', 'python3 tools/soak.py --runs 100 --out /tmp/soak', soak_rows),
]


def _machine(doc: Dict[str, Any]) -> str:
    m = doc.get('machine') or {}
    load = (m.get('load_average') or [None])[0]
    return (f"{m.get('cpu') or 'unknown CPU'}, {m.get('cores', '?')} cores"
            + ('' if load is None else f", load {load:.1f}"))


def section_lines(name: str, label: str, command: str, render: Callable[[Dict], Rows],
                  results: Path) -> List[str]:
    """The table lines of one result: its rows, or one row saying it is not generated yet."""
    doc = read_results(name, results)
    link = f'[{label}](docs/results/{name}.json)'
    if doc is None:
        return [f'| {label} | not generated yet: `{command}` | | | | |']
    try:
        rows = render(doc['figures'])
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ResultsError(f"result {name!r}: figures lack what the table shows ({exc!r})") \
            from None
    lines = []
    for i, row in enumerate(rows):
        first = [link, *row, _machine(doc)] if i == 0 else ['', *row, '']
        lines.append('| ' + ' | '.join(first) + ' |')
    return lines


def block(results: Path) -> str:
    """The generated block, markers included."""
    lines = [BEGIN, *HEADER]
    for section in SECTIONS:
        lines += section_lines(*section, results)
    return '\n'.join([*lines, END])


def replace_block(text: str, new_block: str) -> str:
    """``text`` with its block replaced; ValueError if the markers are not there once each."""
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f'expected one {BEGIN} ... {END} block')
    head, rest = text.split(BEGIN)
    return head + new_block + rest.split(END, 1)[1]


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument('--write', action='store_true', help='rewrite the README block')
    mode.add_argument('--check', action='store_true', help='exit 1 if the block is not current')
    ap.add_argument('--readme', type=Path, default=ROOT / 'README.md')
    ap.add_argument('--results', type=Path, default=ROOT / 'docs' / 'results',
                    help='folder of the generated results (default docs/results)')
    args = ap.parse_args(argv)
    try:
        text = args.readme.read_text()
        new = replace_block(text, block(args.results))
    except (OSError, ValueError) as exc:   # ResultsError is a ValueError
        print(f'readme_results: {args.readme}: {exc}', file=sys.stderr)
        return 2
    if args.check:
        if new != text:
            print(f'readme_results: {args.readme} disagrees with {args.results}; run '
                  f'python tools/readme_results.py --write', file=sys.stderr)
            return 1
        print(f'readme_results: {args.readme} agrees with {args.results}')
        return 0
    args.readme.write_text(new)
    print(f'readme_results: wrote the results block of {args.readme}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
