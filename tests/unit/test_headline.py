"""The held-out benchmark's headline (training.evaluation.headline) on hand-made rows."""
from __future__ import annotations

import pytest

from training.evaluation.headline import headline, ratio_to_reference


def _row(group, condition, by_kind, seed=None, kind='pd', rudder=5.0, done=20):
    rms = sum(by_kind.values()) / len(by_kind)
    return {'condition': condition, 'group': group, 'kind': kind, 'seed': seed,
            'rms_cte_L': rms, 'mean_abs_rudder_deg': rudder, 'n_completed': done, 'n_paths': 24,
            'by_kind': {k: {'rms_cte_L': v} for k, v in by_kind.items()}}


REF = {'sharp_corners': 1.0, 'u_turns': 0.4}


def test_the_ratio_is_the_geometric_mean_over_categories():
    ref = _row('pd_tuned', 'calm', REF)
    # half the error on the corners, twice on the U-turns: level overall
    assert ratio_to_reference(_row('x', 'calm', {'sharp_corners': 0.5, 'u_turns': 0.8}),
                           ref) == pytest.approx(1.0)
    assert ratio_to_reference(_row('x', 'calm', {'sharp_corners': 0.5, 'u_turns': 0.2}),
                           ref) == pytest.approx(0.5)
    assert ratio_to_reference(_row('x', 'calm', {'sharp_corners': 0.5}), ref) is None


def test_groups_average_their_seeds_per_condition_and_the_frontier_is_left_out():
    rows = [_row('pd_tuned', 'calm', REF), _row('pd_tuned', 'wind', REF),
            _row('sac', 'calm', {'sharp_corners': 0.5, 'u_turns': 0.2}, seed=0, rudder=4.0),
            _row('sac', 'calm', {'sharp_corners': 2.0, 'u_turns': 0.8}, seed=1, rudder=6.0,
                 done=10),
            _row('pd_frontier', 'calm', REF, kind='pd_frontier')]
    out = headline({'rows': rows, 'wall_s': 9.0})
    assert out['reference'] == 'pd_tuned' and out['wall_s'] == 9.0
    assert set(out['conditions']) == {'calm', 'wind'}
    sac = out['conditions']['calm']['sac']
    assert sac['n_seeds'] == 2 and sac['ratio_to_reference'] == pytest.approx(1.25)
    assert sac['mean_abs_rudder_deg'] == pytest.approx(5.0) and sac['n_completed'] == 15
    assert 'pd_frontier' not in out['conditions']['calm']
    assert out['conditions']['wind']['pd_tuned']['ratio_to_reference'] == pytest.approx(1.0)


def test_the_benchmark_s_own_ratio_and_completion_v2_are_taken_when_present():
    row = dict(_row('sac', 'calm', REF), v2={'gm_rms_ratio': 0.75}, n_completed_v2=22)
    out = headline({'rows': [_row('pd_tuned', 'calm', REF), row]})['conditions']['calm']
    assert out['sac']['ratio_to_reference'] == 0.75 and out['sac']['n_completed_v2'] == 22
    assert out['pd_tuned']['n_completed_v2'] is None


def test_without_the_reference_there_is_no_ratio():
    out = headline({'rows': [_row('pd', 'calm', REF)]})
    assert out['conditions']['calm']['pd']['ratio_to_reference'] is None
