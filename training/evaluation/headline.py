"""The held-out benchmark's headline, per condition and controller group (pure, no I/O).

For each row of a benchmark result (one controller, or one seed of a learned group, in one
condition) the RMS ratio to the reference controller is the geometric mean over the path
categories c (sharp corners, U-turns, gentle curves, random, the paper's paths) of

    ratio = (prod_c RMS_c / RMS_c,ref) ** (1 / n_c)

so that no category weighs more for holding larger errors (the sharp corners hold most of
every controller's error); below 1 is better than the reference. A group's figure is the mean
over its seeds of each seed's figures. The PD-ILOS frontier (PD tuned at several rudder
budgets) is left out: it is a curve, not a controller.
"""
from __future__ import annotations

import math
from collections import defaultdict
from typing import Any, Dict, List, Optional

REFERENCE = 'pd_tuned'
SKIPPED_KINDS = ('pd_frontier',)


def geometric_ratio(row: Dict[str, Any], ref: Dict[str, Any]) -> Optional[float]:
    """Geometric mean over the reference's categories of RMS_c / RMS_c,ref (None if a
    category is missing or the reference's RMS there is not positive)."""
    cats = ref.get('by_kind') or {}
    logs = []
    for cat, ref_cat in cats.items():
        mine = (row.get('by_kind') or {}).get(cat)
        if not mine or not ref_cat.get('rms_cte_L') or mine.get('rms_cte_L') is None:
            return None
        logs.append(math.log(mine['rms_cte_L'] / ref_cat['rms_cte_L']))
    return math.exp(sum(logs) / len(logs)) if logs else None


def _mean(values: List[Optional[float]]) -> Optional[float]:
    kept = [v for v in values if v is not None]
    return sum(kept) / len(kept) if len(kept) == len(values) and kept else None


def _group_figures(rows: List[Dict[str, Any]], ref: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    return {
        'n_seeds': len(rows),
        'ratio_to_reference': _mean([geometric_ratio(r, ref) if ref else None for r in rows]),
        'rms_cte_L': _mean([r.get('rms_cte_L') for r in rows]),
        'mean_abs_rudder_deg': _mean([r.get('mean_abs_rudder_deg') for r in rows]),
        'n_completed': _mean([r.get('n_completed') for r in rows]),
        'n_paths': rows[0].get('n_paths'),
    }


def headline(result: Dict[str, Any], reference: str = REFERENCE) -> Dict[str, Any]:
    """``{"reference", "conditions": {condition: {group: figures}}, "wall_s"}`` of a
    benchmark result (``training.benchmark``'s ``benchmark.json``), groups in row order."""
    by_condition: Dict[str, Dict[str, List[Dict[str, Any]]]] = defaultdict(dict)
    for row in result['rows']:
        if row.get('kind') in SKIPPED_KINDS:
            continue
        by_condition[row['condition']].setdefault(row['group'], []).append(row)
    conditions = {}
    for condition, groups in by_condition.items():
        ref_rows = groups.get(reference) or [None]
        conditions[condition] = {group: _group_figures(rows, ref_rows[0])
                                 for group, rows in groups.items()}
    return {'reference': reference, 'conditions': conditions, 'wall_s': result.get('wall_s')}
