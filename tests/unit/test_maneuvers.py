"""IMO standard manoeuvres of the KCS model: criteria, plausibility, asymmetry, CLI."""

import json

import pytest

from kcs_sim import maneuvers
from kcs_sim.constants import TIME_SCALE_S


@pytest.fixture(scope="module")
def results():
    return maneuvers.run_all()


def test_imo_limits_for_kcs():
    lim = maneuvers.imo_limits(TIME_SCALE_S)
    assert lim["zz10_first_deg"] == pytest.approx(14.3, abs=0.05)
    assert lim["zz10_second_deg"] == pytest.approx(31.5, abs=0.05)
    assert maneuvers.imo_limits(5.0)["zz10_first_deg"] == 10.0
    assert maneuvers.imo_limits(40.0)["zz10_second_deg"] == 40.0


def test_all_imo_criteria_pass(results):
    summary, _, _ = results
    rows = maneuvers.criteria(summary)
    assert len(rows) == 7
    failed = [name for name, _, _, ok in rows if not ok]
    assert not failed


@pytest.mark.parametrize("side", maneuvers.SIDES)
def test_turning_circle_in_kcs_range(results, side):
    # Band around the approximate published KCS 35 deg values (advance ~3.0-3.5 L, tactical
    # diameter ~3.0-3.6 L), widened by 0.2 L: see docs/sim.md for the sources.
    tc = results[0]["turning"][side]
    assert 2.8 <= tc["advance_L"] <= 3.7
    assert 2.8 <= tc["tactical_diameter_L"] <= 3.8
    assert 0.35 * tc["tactical_diameter_L"] <= tc["transfer_L"] <= 0.6 * tc[
        "tactical_diameter_L"]


def test_turning_circle_regression(results):
    # values of this model (docs/sim.md); guards against accidental changes
    tc = results[0]["turning"]
    assert tc["starboard"]["advance_L"] == pytest.approx(3.002, abs=0.01)
    assert tc["starboard"]["tactical_diameter_L"] == pytest.approx(3.251, abs=0.01)
    assert tc["port"]["advance_L"] == pytest.approx(2.891, abs=0.01)
    assert tc["port"]["tactical_diameter_L"] == pytest.approx(3.034, abs=0.01)


def test_port_starboard_asymmetry(results):
    # gamma_R depends on the sign of beta_P: the port turn is tighter (as measured for KCS)
    tc = results[0]["turning"]
    assert tc["starboard"]["tactical_diameter_L"] - tc["port"]["tactical_diameter_L"] > 0.1
    assert tc["starboard"]["advance_L"] > tc["port"]["advance_L"]


def test_zigzag_overshoots(results):
    zz = results[0]["zigzag"]
    lim = maneuvers.imo_limits()
    first10, second10 = zz["10/10"]["overshoot_deg"]
    first20, second20 = zz["20/20"]["overshoot_deg"]
    assert 0.0 < first10 <= lim["zz10_first_deg"]
    assert 0.0 < second10 <= lim["zz10_second_deg"]
    assert 0.0 < first20 <= lim["zz20_first_deg"]
    assert second10 > first10 and first20 > first10     # the usual ordering for a fast ship
    assert second20 > 0.0


def test_zigzag_reverses_rudder_at_the_heading_threshold(results):
    z = results[2]["10/10"]
    reversals = [k for k in range(1, len(z.delta_c_rad))
                 if z.delta_c_rad[k] != z.delta_c_rad[k - 1]]
    assert len(reversals) >= 2
    for k in reversals[:2]:
        assert abs(abs(z.states[k, 5]) - 0.17453292519943295) < 1e-6   # 10 deg


def test_bad_arguments():
    with pytest.raises(ValueError, match="side"):
        maneuvers.turning_circle("left")
    with pytest.raises(ValueError, match="rudder_deg"):
        maneuvers.zigzag(40.0)


def test_cli_json(capsys):
    assert maneuvers.main(["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"turning", "zigzag"}
    assert set(out["turning"]) == {"starboard", "port"}
    for side in ("starboard", "port"):
        assert set(out["turning"][side]) == {"advance_L", "transfer_L", "tactical_diameter_L"}
    assert set(out["zigzag"]) == {"10/10", "20/20"}
    for name in ("10/10", "20/20"):
        assert len(out["zigzag"][name]["overshoot_deg"]) == 2


def test_cli_table_and_plots(capsys, tmp_path):
    assert maneuvers.main(["--plot", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "PASS" in text and "FAIL" not in text
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["turning_circle.png", "zigzag_10_10.png", "zigzag_20_20.png"]
    assert all(p.stat().st_size > 10_000 for p in tmp_path.iterdir())
