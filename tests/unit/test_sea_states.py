"""Sea states: the named table, strict validation with the field named, the per-step sampler."""
import math

import pytest

from kcs_sim import constants as c
from kcs_sim.sea import (SeaSampler, SeaState, SeaStateError, load_sea_states, parse_sea_state,
                         sea_state)


def test_the_table_holds_every_combination():
    states = load_sea_states()
    for wind in ("calm", "bft4", "bft6", "bft8"):
        for cur in ("", "_c05", "_c10"):
            for speed in ("", "_slow"):
                assert wind + cur + speed in states
    assert len(states) == 24
    assert states["calm"].is_calm
    assert states["bft8_c10_slow"].current.speed_mps == 1.0
    assert states["bft6"].wind.model == "blendermann"
    assert 10.8 <= states["bft6"].wind.speed_mps <= 13.8          # inside Beaufort 6
    assert 0.35 < states["calm_slow"].steady_u_nd < 0.45


@pytest.mark.parametrize("data, field", [
    ({"wind": {"speed_mps": float("nan")}}, "wind.speed_mps"),
    ({"wind": {"speed_mps": -1.0}}, "wind.speed_mps"),
    ({"wind": {"speed_mps": "15"}}, "wind.speed_mps"),
    ({"wind": {"model": "isherwood"}}, "wind.model"),
    ({"wind": {"gust": {"model": "gauss_markov"}}}, "wind"),
    ({"wind": {"speed_mps": 5.0, "from_deg": 90.0, "gust": {"model": "spectrum"}},
      "propeller_rps": 3.5}, "propeller_rps"),
    ({"wind": {"gust": {"std_mps": float("inf")}}}, "wind.gust.std_mps"),
    ({"wind": {"gust": {"time_constant_s": 0.0}}}, "wind.gust.time_constant_s"),
    ({"current": {"speed_mps": 9.0}}, "current.speed_mps"),
    ({"current": {"tidal_amplitude_mps": 0.5}}, "current"),
    ({"current": {"speed": 0.5}}, "current.speed"),
    ({"propeller_rps": 0.0}, "propeller_rps"),
    ({"propeller_rps": True}, "propeller_rps"),
])
def test_bad_sea_states_are_refused_with_the_field_named(data, field):
    with pytest.raises(SeaStateError) as err:
        parse_sea_state(data, "test.yaml", "sea")
    assert err.value.field == "sea." + field
    assert str(err.value).startswith(f"test.yaml: field 'sea.{field}'")


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(SeaStateError, match="unknown sea state 'bft12'.*calm"):
        sea_state("bft12")


def test_bad_file_names_the_state(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("sea_states:\n  rough: {wind: {speed_mps: 200}}\n")
    with pytest.raises(SeaStateError, match="sea_states.rough.wind.speed_mps"):
        load_sea_states(f)


def test_sampler_converts_wind_from_to_and_evaluates_the_tide_at_mid_step():
    sea = SeaState(wind={"speed_mps": c.U_DES_MPS, "from_deg": 90.0},
                   current={"speed_mps": 0.2, "to_deg": 180.0, "tidal_amplitude_mps": 1.0,
                            "tidal_period_s": 3600.0})
    inp = SeaSampler(sea).inputs(100.0, 10.0)
    assert inp["wind_speed_nd"] == pytest.approx(1.0)
    assert inp["wind_to_rad"] == pytest.approx(-math.pi / 2)      # blows to the west
    expect = 0.2 + math.sin(2 * math.pi * 105.0 / 3600.0)
    assert inp["current_speed_nd"] * c.U_DES_MPS == pytest.approx(expect)
    assert inp["current_to_rad"] == pytest.approx(math.pi)


def test_gusts_are_seeded_and_restart_on_reset():
    sea = sea_state("bft6")
    a = SeaSampler(sea)
    first = [a.inputs(5.6 * k, 5.6)["wind_speed_nd"] for k in range(20)]
    a.reset()
    again = [a.inputs(5.6 * k, 5.6)["wind_speed_nd"] for k in range(20)]
    assert first == again
    assert len(set(first)) == 20                                   # it gusts


def test_a_scenario_in_a_named_sea_runs_in_process_and_starts_the_sea_node():
    from pathlib import Path

    from kcs_experiments.scenario_runner import graph_nodes
    from kcs_guidance.controllers import PDILOSController
    from kcs_guidance.paths import load_scenario
    from kcs_guidance.runner import run_closed_loop

    sc = load_scenario("ellipse_storm_slow")
    assert sc.sea.name == "bft8_c05_slow" and not sc.is_calm
    res = run_closed_loop(sc, PDILOSController())
    assert res.termination == "finished"
    assert res.states_nd[0, 0] == pytest.approx(sc.sea.steady_u_nd)
    calm = run_closed_loop(sc, PDILOSController(), sea=sea_state("calm_slow"))
    assert res.metrics["mean_abs_rudder_deg"] > calm.metrics["mean_abs_rudder_deg"]
    nodes = {exe: params for _, exe, params in graph_nodes(sc, "pd", Path("/tmp/x"))}
    assert nodes["disturbance"]["propeller_rps"] == 0.8 and "wind" not in nodes
    assert nodes["simulator"]["require_sea_state"] is True
    assert nodes["simulator"]["initial_surge_mps"] == pytest.approx(
        sc.sea.steady_u_nd * c.U_DES_MPS)
