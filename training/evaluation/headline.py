"""The held-out benchmark's headline, per condition and controller group (pure, no I/O).

For each row of a benchmark result (one controller, or one seed of a learned group, in one
condition) the RMS ratio to the reference controller is the geometric mean over the path
categories (sharp corners, U-turns, gentle curves, random, the paper's paths) of
RMS_c / RMS_c,ref (protocol v2, ``docs/benchmark/protocol.md``): the row's own ``v2`` entry
where the benchmark wrote one, else ``kcs_guidance.metrics.geometric_mean_ratio`` against the
reference row of the same condition. Below 1 is better than the reference. A group's figure is
the mean over its seeds of each seed's figures. The PD-ILOS frontier (PD tuned at several
rudder budgets) is left out: it is a curve, not a controller.
"""
from __future__ import annotations

from collections import defaultdict
from typing import Any, Dict, List, Optional

from kcs_guidance.metrics import geometric_mean_ratio
from training.evaluation.protocol_v2 import rms_by_kind

REFERENCE = 'pd_tuned'
SKIPPED_KINDS = ('pd_frontier',)


def ratio_to_reference(row: Dict[str, Any], ref: Optional[Dict[str, Any]]) -> Optional[float]:
    """The row's geometric-mean RMS ratio to ``ref`` (None without a reference or a category)."""
    if row.get('v2'):
        return row['v2'].get('gm_rms_ratio')
    mine, theirs = rms_by_kind(row), rms_by_kind(ref or {})
    if not theirs or set(theirs) - set(mine):
        return None
    return geometric_mean_ratio({k: mine[k] for k in theirs}, theirs)


def _mean(values: List[Optional[float]]) -> Optional[float]:
    kept = [v for v in values if v is not None]
    return sum(kept) / len(kept) if len(kept) == len(values) and kept else None


def _group_figures(rows: List[Dict[str, Any]], ref: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    return {
        'n_seeds': len(rows),
        'ratio_to_reference': _mean([ratio_to_reference(r, ref) for r in rows]),
        'rms_cte_L': _mean([r.get('rms_cte_L') for r in rows]),
        'mean_abs_rudder_deg': _mean([r.get('mean_abs_rudder_deg') for r in rows]),
        'n_completed': _mean([r.get('n_completed') for r in rows]),
        'n_completed_v2': _mean([r.get('n_completed_v2') for r in rows]),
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
