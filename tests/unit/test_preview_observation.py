"""The preview observation: one definition, equal in the batched training environment, the
controller class and the agent node's message conversion; its spec is checked and round-trips."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.observation import (ObservationSpec, observe_preview, preview_names,
                                      preview_distances_from_names)
from kcs_drl_agent.policy import Actor
from kcs_guidance.progress import PathProgress
from kcs_sim.constants import RUDDER_LIMIT_RAD
from kcs_sim.model import DELTA, PSI, R, STATE_SIZE, U, V, X, Y
from training.config import load_config
from training.envs.paper_mdp import BatchedShipEnv

ROOT = Path(__file__).resolve().parents[2]
PATHS = [np.array([[6.0, 0.0], [6.0, 5.0], [1.0, 5.5], [1.0, 14.0]]),       # 90, then ~170 deg
         np.array([[4.0, 1.0], [9.0, 1.0], [9.0, -4.0], [14.0, -4.0]]),
         np.array([[3.0, -3.0], [6.0, -3.5], [10.0, 2.0], [3.0, 4.0]])]


def _controllers(cfg, n: int) -> list[DDPGController]:
    torch.manual_seed(3)
    actor = Actor(cfg.env.observation_spec.size, cfg.ddpg.actor_hidden)
    with torch.no_grad():                 # a lively policy: the rudder swings both ways
        for p in actor.parameters():
            p.mul_(3.0)
    return [DDPGController(actor, cfg.env.observation_spec, None, cfg.controller.switch_radius_L,
                           cfg.controller.final_radius_L) for _ in range(n)]


def _node_state(state: np.ndarray, k: int) -> np.ndarray:
    """The state as the agent node gets it: through a ShipState message (SI units)."""
    from kcs_common import messages as m
    msg = m.ship_state_msg(state, step=k, time_s=0.0, rudder_command_rad=0.0, controller='x')
    return m.state_nd_from_msg(msg)


@pytest.mark.parametrize("config", ["sac_preview", "td3_preview"])
def test_env_controller_and_node_conversion_give_the_same_observation(config):
    cfg = load_config(ROOT / "training" / "configs" / f"{config}.yaml")
    env = BatchedShipEnv(cfg.env, len(PATHS), seed=5, autoreset=False)
    for i, path in enumerate(PATHS):
        env.reset_ship(i, path)
    ctrls, node_ctrls = _controllers(cfg, len(PATHS)), _controllers(cfg, len(PATHS))
    for i, path in enumerate(PATHS):
        ctrls[i].reset(path, env.states[i])
        node_ctrls[i].reset(path, _node_state(env.states[i], 0))
    worst_node = 0.0
    commands = []
    for k in range(120):
        a = np.empty(len(PATHS))
        for i in range(len(PATHS)):
            delta = ctrls[i].act(env.states[i], cfg.env.dt_nd)
            assert node_ctrls[i].act(_node_state(env.states[i], k), cfg.env.dt_nd) is not None
            np.testing.assert_array_equal(ctrls[i].last_observation, env.obs[i])
            worst_node = max(worst_node, float(np.max(np.abs(
                node_ctrls[i].last_observation - env.obs[i]))))
            a[i] = delta / RUDDER_LIMIT_RAD
        commands.append(a.copy())
        env.step(a)
    assert worst_node < 1e-5          # metres and m/s in the message: float rounding only
    assert np.ptp(np.array(commands)) > 1.0          # the test saw both rudder sides
    assert env.path_s.min() > 5.0                     # and real progress along each path


def test_preview_components_by_hand():
    """A ship 1 L to starboard of a north-going leg, heading east: points and components."""
    names = preview_names((1.0, 12.0))
    spec = ObservationSpec(scale=(1.0,) * len(names), names=names, kind="preview")
    prog = PathProgress(1, *spec.window_L)
    prog.reset_rows([0], [np.array([[0.0, 0.0], [10.0, 0.0]])])
    s = np.zeros(STATE_SIZE)
    s[U], s[V], s[R], s[X], s[Y], s[PSI], s[DELTA] = 0.9, -0.1, 0.2, 2.0, 1.0, math.pi / 2, 0.05
    obs, prog_s, e = observe_preview(prog, s, spec, last_command_rad=-0.3)
    # heading east: body x = dE, body y = -dN for a point (dN, dE) from the ship
    expected = [-1.0, -1.0,                   # 1 L ahead along the path: (3, 0)
                -1.0, -12.0,                  # 12 L ahead: past the end, straight on (14, 0)
                1.0, 0.9, -0.1, 0.2, 0.05, -0.3]
    np.testing.assert_allclose(obs, expected, atol=1e-6)
    assert prog_s == pytest.approx(2.0) and e == pytest.approx(1.0)


def test_spec_round_trips_and_bad_names_are_refused():
    names = preview_names((0.5, 2.0, 10.0), disturbance=True)
    spec = ObservationSpec(scale=(2.0,) * len(names), names=names, kind="preview",
                           window_L=(0.5, 4.0))
    again = ObservationSpec.from_dict(spec.to_dict())
    assert again == spec and again.preview_distances_L == (0.5, 2.0, 10.0)
    assert again.extras == ("relative_wind_u_nd", "relative_wind_v_nd", "current_u_nd",
                            "current_v_nd")
    assert preview_distances_from_names(names) == (0.5, 2.0, 10.0)
    bad = [names[2:3] + names[1:],                                    # x and y out of pairs
           preview_names((2.0, 1.0)),                                 # not increasing
           preview_names((1.0,))[:-1],                                # last_command missing
           preview_names((1.0,)) + ("next_turn_rad",)]                # a paper extra
    for b in bad:
        with pytest.raises(ValueError, match="preview observation's names"):
            ObservationSpec(scale=(1.0,) * len(b), names=b, kind="preview")
    with pytest.raises(ValueError, match="window_ahead_L"):
        ObservationSpec(scale=(1.0,) * len(names), names=names, kind="preview",
                        window_L=(1.0, 0.0))
    with pytest.raises(ValueError, match="kind"):
        ObservationSpec(kind="lookahead")


def test_a_preview_policy_file_loads_and_the_agents_configured_observation_is_checked(tmp_path):
    from kcs_drl_agent.policy import PolicyLoadError, save_policy

    names = preview_names((1.0, 4.0))
    spec = ObservationSpec(scale=(1.0,) * len(names), names=names, kind="preview",
                           window_L=(0.5, 2.5))
    _, meta = save_policy(Actor(spec.size, (8, 8)), tmp_path / "p",
                          {"observation": spec.to_dict()})
    ctrl = DDPGController.from_file(meta, observation_names=names)
    assert ctrl.spec == spec and ctrl.progress.window_ahead_L == 2.5
    with pytest.raises(PolicyLoadError, match="does not match the agent's configured"):
        DDPGController.from_file(meta, observation_names=preview_names((1.0, 5.0)))
    with pytest.raises(PolicyLoadError, match="agent configuration"):
        DDPGController.from_file(meta, observation_names=names[:3])


def test_a_preview_controller_ends_by_progress_where_its_waypoint_manager_would_not():
    cfg = load_config(ROOT / "training" / "configs" / "sac_preview.yaml")
    ctrl = _controllers(cfg, 1)[0]
    path = np.array([[10.0, 0.0], [10.0, 4.0], [0.0, 4.0]])      # a U-turn, cut 1.5 L inside
    track = [(x, 0.0, 0.0) for x in np.arange(0.0, 8.5, 0.5)] + [(8.5, 1.0, 90.0),
             (8.5, 2.5, 135.0)] + [(x, 4.2, 180.0) for x in np.arange(8.0, -1.5, -0.5)]
    state = np.zeros(STATE_SIZE)
    state[U] = 1.0
    ctrl.reset(path, state)
    ends = []
    for x, y, psi_deg in track:
        state[X], state[Y], state[PSI] = x, y, math.radians(psi_deg)
        assert ctrl.act(state, cfg.env.dt_nd) is not None
        ends.append(ctrl.finished)
    assert not ctrl.waypoints.finished                 # its manager still waits for (10, 0)
    first = ends.index(True)
    assert track[first][0] <= 0.5 and not any(ends[:first])
    ctrl.reset(path, np.r_[np.zeros(3), 0.0, 0.0, 0.0, 0.0] + np.eye(STATE_SIZE)[U])
    assert not ctrl.finished                           # a new path starts unfinished
