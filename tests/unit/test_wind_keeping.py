"""Wind-keeping report: steady rudder, drift and crab to hold a straight track."""
import math

import pytest

from kcs_sim import constants as c
from kcs_sim.maneuvers import main
from kcs_sim.model import steady_surge_nd
from kcs_sim.wind_keeping import steady_state


def test_calm_needs_no_rudder_and_a_current_only_a_crab_angle():
    calm = steady_state(0.0, 0.0, c.PROP_REV_S)
    assert calm["solved"] and abs(calm["rudder_deg"]) < 1e-9 and abs(calm["crab_deg"]) < 1e-9
    cur = steady_state(0.0, 1.0, 0.8, "paper")
    u = steady_surge_nd(0.8) * c.U_DES_MPS
    # relative-velocity form: a uniform current needs no force, only the heading into it
    assert abs(cur["rudder_deg"]) < 1e-6 and abs(cur["drift_deg"]) < 1e-6
    assert cur["crab_deg"] == pytest.approx(math.degrees(math.asin(1.0 / u)), abs=1e-6)


def test_rudder_grows_with_the_wind_and_the_slow_ship_loses_in_a_storm():
    r = [abs(steady_state(w, 0.0, 0.8)["rudder_deg"]) for w in (6.7, 12.3, 19.0)]
    assert r[0] < r[1] < r[2]
    assert r[2] / r[1] == pytest.approx((19.0 / 12.3) ** 2, rel=0.35)   # roughly square law
    assert steady_state(26.5, 0.0, 0.8)["verdict"] == "cannot hold"
    assert steady_state(19.0, 0.0, c.PROP_REV_S)["verdict"] == "holds"


def test_maneuvers_cli_gains_the_report_only_with_the_flag(capsys):
    import json
    main(["--json"])
    plain = json.loads(capsys.readouterr().out)
    assert "wind_keeping" not in plain
    main(["--json", "--wind-keeping"])
    full = json.loads(capsys.readouterr().out)
    assert {k: v for k, v in full.items() if k != "wind_keeping"} == plain
    assert len(full["wind_keeping"]["blendermann"]) == 2 * 4 * 3
