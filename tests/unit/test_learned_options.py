"""Observation and action options of the learned agent (config, not code forks).

Residual with a zero correction is PD-ILOS exactly; the training env's observation equals the
controller's (the agent node's object) for the same states; save/load keeps the actions; a
policy whose options differ from the agent's configuration, or an unknown option, is refused
naming both / the field.
"""
import math

import numpy as np
import pytest
import torch

from kcs_drl_agent.action import ActionSpec
from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.observation import EXTRA_NAMES, OBSERVATION_NAMES, Disturbance, ObservationSpec
from kcs_drl_agent.policy import Actor, PolicyLoadError, save_policy
from kcs_guidance.controllers import PDILOSController
from kcs_guidance.paths import Scenario
from kcs_guidance.runner import run_closed_loop
from kcs_sim.constants import RUDDER_LIMIT_RAD
from kcs_sim.model import DELTA
from training.config import ConfigError, config_from_dict
from training.envs.paper_mdp import BatchedShipEnv, EnvConfig

RICH = OBSERVATION_NAMES + EXTRA_NAMES
SHARP = np.array([[10.0, 1.0], [14.0, 9.0], [6.0, 14.0], [4.0, 24.0]])


def _zero_actor(n: int) -> Actor:
    torch.manual_seed(0)
    actor = Actor(n)
    with torch.no_grad():
        actor.net[-1].weight.zero_()
        actor.net[-1].bias.zero_()
    return actor


def _random_actor(n: int, seed: int = 1) -> Actor:
    torch.manual_seed(seed)
    return Actor(n)


@pytest.mark.parametrize("name", ["ellipse_calm", "sharp"])
def test_residual_with_zero_correction_is_pd_ilos_exactly(name):
    sc = Scenario("sharp", SHARP) if name == "sharp" else name
    spec = ObservationSpec(names=RICH, scale=(1.0,) * len(RICH))
    ctrl = DDPGController(_zero_actor(spec.size), spec, switch_radius_L=2.0,
                          action=ActionSpec(mode="residual", residual_limit_deg=10.0))
    a = run_closed_loop(sc, ctrl)
    b = run_closed_loop(sc, PDILOSController())
    assert a.termination == b.termination == "finished"
    np.testing.assert_array_equal(a.rudder_cmd_rad, b.rudder_cmd_rad)
    np.testing.assert_array_equal(a.states_nd, b.states_nd)
    # and a non-zero correction moves the command, bounded by residual_limit_deg
    moved = run_closed_loop(sc, DDPGController(_random_actor(spec.size), spec, switch_radius_L=2.0,
                                               action=ActionSpec(mode="residual")))
    n = min(len(moved.rudder_cmd_rad), len(b.rudder_cmd_rad))
    assert not np.array_equal(moved.rudder_cmd_rad[:n], b.rudder_cmd_rad[:n])
    assert np.abs(moved.rudder_cmd_rad).max() <= RUDDER_LIMIT_RAD


def test_residual_env_with_zero_correction_commands_pd_ilos():
    cfg = EnvConfig(action_mode="residual", episode_waypoints=3)
    env = BatchedShipEnv(cfg, 2, seed=5)
    env.reset()
    pds = [PDILOSController() for _ in range(2)]
    for i, pd in enumerate(pds):
        pd.reset(env.paths[i], env.states[i])
    for _ in range(40):
        want = [pd.act(env.states[i], cfg.dt_nd) for i, pd in enumerate(pds)]
        _, _, term, trunc, info = env.step(np.zeros(2))
        np.testing.assert_array_equal(info["rudder_command_rad"], want)
        if (term | trunc).any():
            break


def test_training_observation_equals_the_controllers_for_the_same_states():
    wind = Disturbance(wind_speed_nd=1.4, wind_to_rad=0.7)
    cfg = EnvConfig(observation_names=RICH, observation_scale=(1.0,) * len(RICH),
                    episode_waypoints=4, min_turn_deg=70.0, max_turn_deg=120.0,
                    wind_speed_nd=wind.wind_speed_nd, wind_to_rad=wind.wind_to_rad)
    env = BatchedShipEnv(cfg, 1, seed=3, autoreset=False)
    obs = env.reset()
    ctrl = DDPGController(_random_actor(cfg.observation_spec.size), cfg.observation_spec,
                          switch_radius_L=cfg.switch_radius_L, final_radius_L=cfg.goal_radius_L)
    ctrl.disturbance = wind
    ctrl.reset(env.paths[0], env.states[0])
    rng = np.random.default_rng(0)
    seen_switch = False
    for _ in range(120):
        ctrl.act(env.states[0], cfg.dt_nd)
        np.testing.assert_array_equal(ctrl.last_observation, obs[0])
        seen_switch |= ctrl.waypoints.active_index > 0
        obs, _, term, trunc, _ = env.step(rng.uniform(-0.3, 0.3, 1))
        if term[0] or trunc[0]:
            break
    names = list(cfg.observation_spec.names)
    assert obs[0][names.index("rudder_angle_rad")] == np.float32(env.states[0][DELTA])
    assert obs[0][names.index("relative_wind_u_nd")] != obs[0][names.index("current_u_nd")] == 0


def test_save_load_gives_identical_actions_with_options(tmp_path):
    spec = ObservationSpec(names=OBSERVATION_NAMES + ("next_turn_rad", "rudder_angle_rad"),
                           scale=(4.0, 3.14, 20.0, 0.25, 1.0, 0.6))
    act = ActionSpec(mode="residual", residual_limit_deg=7.5, pd_ilos={"kp": 3.0})
    actor = _random_actor(spec.size, seed=4)
    save_policy(actor, tmp_path / "p", {"observation": spec.to_dict(), "action": act.to_dict(),
                                        "controller": {"switch_radius_L": 2.0}})
    loaded = DDPGController.from_file(tmp_path / "p.json",
                                      observation_names=spec.names, action_mode="residual")
    assert loaded.action == act and loaded.spec == spec
    a = run_closed_loop(Scenario("sharp", SHARP), loaded)
    b = run_closed_loop(Scenario("sharp", SHARP),
                        DDPGController(actor, spec, {"controller": {"switch_radius_L": 2.0}},
                                       action=act))
    np.testing.assert_array_equal(a.rudder_cmd_rad, b.rudder_cmd_rad)


def test_mismatched_options_are_refused_naming_both(tmp_path):
    spec = ObservationSpec()
    save_policy(Actor(4), tmp_path / "p", {"observation": spec.to_dict()})
    with pytest.raises(PolicyLoadError, match=r"policy's observation .*yaw_rate_nd'\] does not "
                                              r"match the agent's configured observation .*next_turn"):
        DDPGController.from_file(tmp_path / "p.json",
                                 observation_names=OBSERVATION_NAMES + ("next_turn_rad",))
    with pytest.raises(PolicyLoadError, match="action mode 'absolute' .* configured action mode "
                                              "'residual'"):
        DDPGController.from_file(tmp_path / "p.json", action_mode="residual")
    DDPGController.from_file(tmp_path / "p.json", observation_names=OBSERVATION_NAMES,
                             action_mode="absolute")


def test_unknown_option_names_are_refused_with_the_field(tmp_path):
    with pytest.raises(ValueError, match=r"unknown component\(s\) \['sonar'\]"):
        ObservationSpec(names=OBSERVATION_NAMES + ("sonar",), scale=(1.0,) * 5)
    with pytest.raises(ValueError, match="action mode: unknown 'delta'"):
        ActionSpec(mode="delta")
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['gain'\]"):
        ActionSpec.from_dict({"mode": "residual", "gain": 2})
    with pytest.raises(ConfigError, match=r"field 'env'.*action_mode.*unknown 'delta'"):
        config_from_dict({"env": {"action_mode": "delta"}}, "x.yaml")
    with pytest.raises(ConfigError, match=r"field 'env'.*observation_names.*sonar"):
        config_from_dict({"env": {"observation_names": list(OBSERVATION_NAMES) + ["sonar"],
                                  "observation_scale": [1.0] * 5}}, "x.yaml")
    save_policy(Actor(4), tmp_path / "p", {"observation": ObservationSpec().to_dict(),
                                           "action": {"mode": "bogus"}})
    with pytest.raises(PolicyLoadError, match="bad action definition.*bogus"):
        DDPGController.from_file(tmp_path / "p.json")
    save_policy(Actor(4), tmp_path / "good", {"observation": ObservationSpec().to_dict()})
    with pytest.raises(PolicyLoadError, match="agent configuration.*sonar"):
        DDPGController.from_file(tmp_path / "good.json",
                                 observation_names=OBSERVATION_NAMES + ("sonar",))


def test_default_env_draws_and_turns_are_todays():
    # min_turn_deg = 0 keeps the draw sequence of U(-max, max): same paths as before the option
    a = BatchedShipEnv(EnvConfig(episode_waypoints=4), 1, seed=9)
    b = BatchedShipEnv(EnvConfig(episode_waypoints=4, min_turn_deg=0.0), 1, seed=9)
    np.testing.assert_array_equal(a.sample_path(), b.sample_path())
    sharp = BatchedShipEnv(EnvConfig(episode_waypoints=6, min_turn_deg=80.0, max_turn_deg=130.0),
                           1, seed=9).sample_path()
    d = np.diff(sharp, axis=0)
    turns = np.degrees(np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(d[:, 1], d[:, 0]))))))
    assert turns.min() >= 80 - 1e-9 and turns.max() <= 130 + 1e-9
    assert math.isfinite(turns.sum())


def test_a_residual_run_saves_and_validates_a_residual_policy(tmp_path):
    """The residual config's policy file carries its action (mode, bound, PD-ILOS base), so
    the training's validation and the agent run PD-ILOS plus the correction, not the
    correction alone as an absolute rudder."""
    from kcs_guidance.controllers import PDILOSConfig, PDILOSController
    from kcs_guidance.runner import run_closed_loop
    from training.train import Trainer
    from training_kit import tiny_config

    cfg = tiny_config("ddpg_residual")
    cfg.validation.interval_steps = cfg.validation.start_after_steps = 480
    cfg.validation.n_paths, cfg.validation.n_episodes = 1, 2
    tr = Trainer(cfg, tmp_path / "run", progress=False)
    tr.run()
    ctrl = DDPGController.from_file(tmp_path / "run" / "policy_final", action_mode="residual")
    assert ctrl.action == cfg.env.action_spec and ctrl.action.residual_limit_deg == 5.0
    # With the correction zeroed, the loaded controller is the base PD-ILOS exactly, and the
    # validation figures of the run came from the same composition.
    with torch.no_grad():
        for p in ctrl.actor.parameters():
            p.zero_()
    zero = DDPGController(ctrl.actor, ctrl.spec, ctrl.metadata)
    base = PDILOSController(PDILOSConfig(**cfg.env.residual_pd_ilos))
    a = run_closed_loop("ellipse_calm", zero, max_time_nd=30.0)
    b = run_closed_loop("ellipse_calm", base, max_time_nd=30.0)
    np.testing.assert_array_equal(a.rudder_cmd_rad, b.rudder_cmd_rad)
    val = tr.validate(0)
    assert val["mean_abs_rudder_deg"] < 30.0     # an absolute reading saturates at 35 deg
