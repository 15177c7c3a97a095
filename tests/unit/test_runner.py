"""In-process closed loop: PD-ILOS on the paper's paths, the runner's contract, the CLI."""

import json
import math

import numpy as np
import pytest

from kcs_guidance.controllers import Controller, PDILOSController
from kcs_guidance.metrics import compute_metrics
from kcs_guidance.paths import Scenario, load_scenario
from kcs_guidance.runner import (FINISHED, INVALID_COMMAND, MAX_TIME, MODEL_DOMAIN_ERROR,
                                 main, run_closed_loop)
from kcs_sim.constants import RUDDER_LIMIT_RAD, TIME_SCALE_S
from kcs_sim.model import DELTA, X, Y


class ConstantRudder:
    """A stand-in controller (duck-typed): fixed rudder, finishes after ``finish_after`` acts."""

    name = "constant"

    def __init__(self, delta_rad=0.0, finish_after=None):
        self.delta_rad = delta_rad
        self.finish_after = finish_after
        self.calls = 0
        self.reset_args = None

    def reset(self, waypoints_L, state_nd):
        self.reset_args = (np.array(waypoints_L), np.array(state_nd))
        self.calls = 0

    def act(self, state_nd, dt_nd):
        self.calls += 1
        return self.delta_rad

    @property
    def finished(self):
        return self.finish_after is not None and self.calls > self.finish_after


@pytest.mark.parametrize("name", ["ellipse_calm", "ellipse_wind", "eight_calm", "eight_wind"])
def test_pd_ilos_completes_the_papers_paths(name):
    res = run_closed_loop(name, PDILOSController())
    m = res.metrics
    assert res.termination == FINISHED
    assert m["completed"] and m["waypoints_reached"] == m["n_waypoints"]
    assert m["rms_cte_L"] < 0.35
    assert m["max_cte_L"] < 0.7
    assert np.max(np.abs(res.rudder_rad)) <= RUDDER_LIMIT_RAD + 1e-12
    assert np.max(np.abs(res.rudder_cmd_rad)) <= RUDDER_LIMIT_RAD + 1e-12
    # ends near the last waypoint (within the final circle, or past its normal close by)
    end = res.states_nd[-1, [X, Y]]
    assert np.hypot(*(end - res.waypoints_L[-1])) < 1.0


@pytest.mark.parametrize("q", [1, 2, 3, 4])
def test_pd_ilos_reaches_the_single_waypoints(q):
    res = run_closed_loop(f"quadrant_{q}", PDILOSController())
    assert res.termination == FINISHED and res.metrics["completed"]


def test_the_wind_of_the_scenario_reaches_the_model():
    calm = run_closed_loop("ellipse_calm", PDILOSController())
    wind = run_closed_loop("ellipse_wind", PDILOSController())
    assert wind.wind_speed_mps > 0.0
    n = min(len(calm.time_nd), len(wind.time_nd))
    assert np.max(np.abs(calm.states_nd[:n] - wind.states_nd[:n])) > 1e-3


def test_wind_from_the_east_pushes_a_drifting_ship_west():
    sc = Scenario(name="drift", waypoints_L=np.array([[100.0, 0.0]]))
    east = Scenario(name="drift", waypoints_L=np.array([[100.0, 0.0]]),
                    wind_speed_mps=30.0, wind_from_deg=90.0)
    r0 = run_closed_loop(sc, ConstantRudder(), max_time_nd=30.0)
    r1 = run_closed_loop(east, ConstantRudder(), max_time_nd=30.0)
    assert abs(r0.y_L[-1]) < 1e-9
    assert r1.y_L[-1] < -0.01


def test_arrays_are_consistent_and_metrics_come_from_them():
    sc = load_scenario("eight_calm")
    res = run_closed_loop(sc, PDILOSController())
    n = len(res.rudder_cmd_rad)
    assert res.states_nd.shape == (n + 1, 7)
    assert res.time_nd.shape == (n + 1,)
    np.testing.assert_allclose(res.time_nd, 0.3 * np.arange(n + 1))
    np.testing.assert_allclose(res.time_s, res.time_nd * TIME_SCALE_S)
    np.testing.assert_allclose(res.states_nd[0, [X, Y]], sc.start_xy_L)
    np.testing.assert_allclose(res.rudder_rad, res.states_nd[:, DELTA])
    again = compute_metrics(res.time_s, res.x_L, res.y_L, res.rudder_rad, sc.waypoints_L,
                            start_xy_L=sc.start_xy_L)
    assert again == res.metrics


def test_runner_is_deterministic():
    a = run_closed_loop("ellipse_wind", PDILOSController())
    b = run_closed_loop("ellipse_wind", PDILOSController())
    np.testing.assert_array_equal(a.states_nd, b.states_nd)
    np.testing.assert_array_equal(a.rudder_cmd_rad, b.rudder_cmd_rad)


def test_any_object_with_reset_act_finished_works():
    ctrl = ConstantRudder(delta_rad=0.05, finish_after=5)
    sc = load_scenario("quadrant_1")
    res = run_closed_loop(sc, ctrl)
    assert res.termination == FINISHED
    # finished is seen after the 6th act, whose command is not applied: 5 steps
    assert len(res.rudder_cmd_rad) == 5 and ctrl.calls == 6
    np.testing.assert_allclose(res.rudder_cmd_rad, 0.05)
    np.testing.assert_allclose(ctrl.reset_args[0], sc.waypoints_L)
    assert res.controller == "constant"
    assert isinstance(PDILOSController(), Controller)


def test_time_limit():
    res = run_closed_loop("quadrant_1", ConstantRudder(), max_time_nd=3.0)
    assert res.termination == MAX_TIME
    assert len(res.rudder_cmd_rad) == 10
    assert res.time_nd[-1] == pytest.approx(3.0)
    assert not res.metrics["completed"]


def test_leaving_the_model_domain_is_recorded_not_raised():
    sc = Scenario(name="too_slow", waypoints_L=np.array([[10.0, 0.0]]), start_u_nd=0.04)
    res = run_closed_loop(sc, ConstantRudder())
    assert res.termination == MODEL_DOMAIN_ERROR
    assert "u_nd" in res.message
    assert len(res.rudder_cmd_rad) == 0 and res.states_nd.shape == (1, 7)
    assert res.metrics == {}


@pytest.mark.parametrize("command", [None, math.nan])
def test_a_controller_without_a_command_ends_the_episode(command):
    ctrl = ConstantRudder(delta_rad=command)
    ctrl.last_reason = "no observation"
    res = run_closed_loop("quadrant_1", ctrl)
    assert res.termination == INVALID_COMMAND
    assert "no observation" in res.message
    assert len(res.rudder_cmd_rad) == 0


def test_a_missed_waypoint_ends_by_passing_the_normal_not_by_circling():
    # a last waypoint too close abeam to turn onto: passed at more than its 0.5 L circle
    sc = Scenario(name="sharp", waypoints_L=np.array([[10.0, 0.0], [10.5, 3.0]]))
    res = run_closed_loop(sc, PDILOSController(switch_radius_L=0.2))
    assert res.termination == FINISHED
    end = res.states_nd[-1, [X, Y]]
    assert np.hypot(*(end - sc.waypoints_L[-1])) > 0.5
    assert np.ptp(res.psi_rad) < math.pi                 # never turned round to chase it
    assert res.metrics["waypoints_reached"] == 1 and not res.metrics["completed"]


def test_cli_json_and_table(capsys):
    assert main(["--scenario", "ellipse_calm", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == "ellipse_calm" and out["termination"] == FINISHED
    for key in ("rms_cte_L", "mean_abs_rudder_deg", "rudder_rate_rms_deg_s", "rudder_tv_deg",
                "time_s", "waypoints_reached", "completed"):
        assert key in out
    assert out["config"]["kp"] == 2.5 and out["config"]["kd"] == 4.0
    assert main(["--scenario", "quadrant_1", "eight_calm"]) == 0
    table = capsys.readouterr().out
    assert "| quadrant_1 |" in table and "| eight_calm |" in table


def test_scenario_by_file_path(tmp_path):
    p = tmp_path / "leg.yaml"
    p.write_text("path:\n  waypoints_L: [[12.0, 0.0], [12.0, 8.0]]\n"
                 "start: {x_L: 0.0, y_L: 0.0, psi_deg: 0.0, u_nd: 1.0}\n", encoding="utf-8")
    res = run_closed_loop(p, PDILOSController())
    assert res.scenario == "leg" and res.termination == FINISHED
    assert res.metrics["completed"]
