"""Snapshot selection on effort and error (training.evaluation.validation.selection_key)."""
import pytest

from training.config import ConfigError, ValidationConfig, config_from_dict
from training.evaluation.validation import is_better_snapshot, selection_key


def _res(n, rms, rudder, success=1.0):
    return {"n_completed": n, "rms_cte_L": rms, "mean_abs_rudder_deg": rudder,
            "success_rate": success}


def test_default_rule_is_todays_paths_then_rms():
    v = ValidationConfig()
    assert selection_key(_res(8, 0.2, 9.0)) == (-8, 0.2)
    assert is_better_snapshot(_res(8, 0.2, 20.0), _res(8, 0.21, 4.0), v)   # rudder ignored
    assert is_better_snapshot(_res(8, 0.5, 4.0), _res(7, 0.1, 4.0), v)     # paths first
    assert not is_better_snapshot(_res(8, 0.1, 4.0), None, ValidationConfig(min_success=1.1))
    assert is_better_snapshot(_res(8, 0.1, 4.0), None, v)
    assert not is_better_snapshot(_res(8, 0.2, 4.0), _res(8, 0.2, 4.0), v)  # ties keep the old


def test_error_and_effort_prices_rudder_in_path_error():
    v = ValidationConfig(selection_rule="error_and_effort",
                         selection_rudder_weight_L_per_deg=0.02)
    # 0.20 + 0.02 * 4 = 0.28 beats 0.18 + 0.02 * 6 = 0.30
    assert is_better_snapshot(_res(8, 0.20, 4.0), _res(8, 0.18, 6.0), v)
    assert not is_better_snapshot(_res(8, 0.18, 6.0), _res(8, 0.20, 4.0), v)
    assert selection_key(_res(8, 0.2, 4.0), "error_and_effort", 0.02) == pytest.approx((-8, 0.28))


def test_unknown_rule_or_bad_weight_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match=r"f.yaml: field 'validation.selection_rule': unknown 'best'"):
        config_from_dict({"validation": {"selection_rule": "best"}}, "f.yaml")
    with pytest.raises(ConfigError, match="selection_rudder_weight_L_per_deg"):
        config_from_dict({"validation": {"selection_rudder_weight_L_per_deg": -1}}, "f.yaml")


def test_priced_error_ignores_the_completion_count():
    v = ValidationConfig(selection_rule="priced_error", selection_rudder_weight_L_per_deg=0.02)
    # one path done by the 0.5 L rule does not outrank 0.28 against 0.90
    assert is_better_snapshot(_res(0, 0.20, 4.0), _res(1, 0.70, 10.0), v)
    assert selection_key(_res(1, 0.2, 4.0), "priced_error", 0.02) == pytest.approx((0.0, 0.28))
