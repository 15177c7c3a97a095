"""PD-ILOS against DDPG per case: runs grouped by (path, wind) and the relative differences of
their metrics."""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

from .loading import METRIC_ROWS, Run, finite_or_none

BASELINE, CHALLENGER = 'pd', 'ddpg'


def relative_difference_pct(baseline, challenger) -> Optional[float]:
    """(challenger - baseline) / |baseline| in % (None when undefined)."""
    b, c = finite_or_none(baseline), finite_or_none(challenger)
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
