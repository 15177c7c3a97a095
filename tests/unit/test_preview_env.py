"""The preview controllers' training environment: the path reward by hand, its end and
truncation, the mixed training paths, the checkpoint, and refused options."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from kcs_sim.model import PSI, R, X, Y
from training.config import load_config
from training.envs.paper_mdp import BatchedShipEnv, EnvConfig
from training.envs.training_paths import mixed_path

ROOT = Path(__file__).resolve().parents[2]
NORTH = np.array([[20.0, 0.0]])          # one leg due north from the start


def _cfg(**changes) -> EnvConfig:
    base = load_config(ROOT / "training" / "configs" / "sac_preview.yaml").env
    return dataclasses.replace(base, **{"sea": None, **changes})


def test_path_reward_is_progress_minus_distance_and_rudder_by_hand():
    cfg = _cfg()
    env = BatchedShipEnv(cfg, 1, seed=0, autoreset=False)
    env.reset_ship(0, NORTH)
    a_prev = 0.0
    for a in (0.5, -0.2, 0.3):
        x0 = env.states[0, X]
        _, rew, term, trunc, _ = env.step(np.array([a]))
        x, y = env.states[0, X], env.states[0, Y]
        # on a straight leg north from the origin: progress = x, error = y (east = starboard)
        want = ((x - x0) / cfg.dt_nd - abs(y) - cfg.rudder_angle_penalty * a * a
                - cfg.rudder_change_penalty * (a - a_prev) ** 2)
        assert rew[0] == pytest.approx(want, rel=1e-6, abs=1e-6)
        assert env.path_e[0] == pytest.approx(y) and env.path_s[0] == pytest.approx(x)
        assert not (term[0] or trunc[0])
        a_prev = a


def _steer_home(env: BatchedShipEnv) -> np.ndarray:
    """A plain heading keeper towards north with yaw damping (normalised action)."""
    s = env.states
    return np.clip(-2.0 * s[:, PSI] - 3.0 * s[:, R] - 0.5 * s[:, Y], -1.0, 1.0)


def test_the_end_pays_no_bonus_and_is_a_success_near_the_path():
    env = BatchedShipEnv(_cfg(), 1, seed=0, autoreset=False)
    env.reset_ship(0, NORTH)
    for _ in range(200):
        _, rew, term, trunc, info = env.step(_steer_home(env))
        assert rew[0] < 2.0                               # never a waypoint or goal bonus
        if term[0] or trunc[0]:
            break
    assert term[0] and info["success"][0] and not trunc[0]
    assert env.states[0, X] >= 19.4


def test_off_the_path_is_a_bootstrapped_truncation_not_a_terminal():
    env = BatchedShipEnv(_cfg(off_path_limit_L=1.0), 1, seed=0, autoreset=False)
    env.reset_ship(0, np.array([[0.0, 20.0]]))            # the path runs east, the ship north
    for _ in range(60):
        _, _, term, trunc, info = env.step(np.zeros(1))
        if term[0] or trunc[0]:
            break
    assert trunc[0] and not term[0] and info["missed"][0] and not info["success"][0]
    assert abs(env.path_e[0]) > 1.0


def test_mixed_paths_cover_sharp_corners_arcs_and_long_and_short_legs():
    cfg = _cfg()
    rng = np.random.default_rng(1)
    turns, legs, bearings = [], [], []
    for _ in range(300):
        wp = mixed_path(rng, cfg)
        assert wp.shape == (cfg.episode_waypoints, 2)
        d = np.diff(np.vstack(([0.0, 0.0], wp)), axis=0)
        legs += np.hypot(d[:, 0], d[:, 1]).tolist()
        heading = np.arctan2(d[:, 1], d[:, 0])
        bearings.append(math.degrees(heading[0]))
        turns += np.degrees(np.abs(np.angle(np.exp(1j * np.diff(heading))))).tolist()
    turns, legs = np.array(turns), np.array(legs)
    assert legs.min() > cfg.switch_radius_L and legs.max() > 20.0 and legs.min() < 3.0
    assert turns.max() <= 160.0 + 1e-9 and (turns > 150.0).sum() > 5
    assert ((turns > 0.5) & (turns < 20.0)).sum() > 200               # the chords of arcs
    assert max(abs(b) for b in bearings) <= cfg.first_leg_max_bearing_deg + 1e-9


def test_a_checkpoint_continues_the_preview_env_bit_for_bit():
    cfg = _cfg()
    rng = np.random.default_rng(4)
    env = BatchedShipEnv(cfg, 4, seed=2)
    env.reset()
    for _ in range(30):
        env.step(rng.uniform(-1, 1, 4))
    twin = BatchedShipEnv(cfg, 4, seed=99)
    twin.reset()
    twin.load_state_dict(env.state_dict())
    np.testing.assert_array_equal(twin.obs, env.obs)
    for _ in range(20):
        a = rng.uniform(-1, 1, 4)
        np.testing.assert_array_equal(twin.step(a)[0], env.step(a)[0])


@pytest.mark.parametrize("field, value", [("reward_kind", "distance"), ("path_kind", "spiral"),
                                          ("arc_chord_L", (0.5, 4.0)),
                                          ("arc_radius_L", (2.0, 60.0)),
                                          ("off_path_limit_L", 0.0),
                                          ("observation_kind", "lookahead")])
def test_bad_options_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        _cfg(**{field: value})

