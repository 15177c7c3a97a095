"""Training env disturbances: off = the paper's MDP, fixed sea state, randomised."""
import numpy as np
import pytest

from kcs_sim import constants as c
from kcs_common.config_io import ConfigError
from kcs_sim.model import step_nd
from training.envs.paper_mdp import BatchedShipEnv, EnvConfig
from training.envs.sea import sea_config


def _roll(cfg, n=4, steps=40, seed=3):
    env = BatchedShipEnv(cfg, n, seed=seed, autoreset=False)
    env.reset()
    actions = np.sin(np.arange(steps)[:, None] * 0.3 + np.arange(n)[None, :])
    states = [env.states.copy()]
    for a in actions:
        env.step(a)
        states.append(env.states.copy())
    return env, np.array(states)


def test_off_is_the_calm_mdp_bit_for_bit():
    _, off = _roll(EnvConfig())
    _, explicit = _roll(EnvConfig(sea={"mode": "off"}))
    assert np.array_equal(off, explicit)
    # and it is the model stepped with no disturbance at all
    env = BatchedShipEnv(EnvConfig(), 4, seed=3, autoreset=False)
    env.reset()
    s = env.states.copy()
    a = np.sin(np.arange(4) * 1.0)
    env.step(a)
    assert np.array_equal(env.states, step_nd(s, a * c.RUDDER_LIMIT_RAD, 0.3, 0.0, 0.0, 3))


def test_fixed_sea_state_pushes_the_ships_and_starts_them_at_the_sea_speed():
    _, calm = _roll(EnvConfig())
    env, sea = _roll(EnvConfig(sea={"mode": "fixed", "sea_state": "bft8_c10_slow"}))
    assert sea[0, 0, 0] == pytest.approx(0.416, abs=0.01)       # slow revolutions
    assert env.disturbances.wind_model == "blendermann"
    assert np.max(np.abs(sea[-1, :, 3:5] - calm[-1, :, 3:5])) > 0.5


def test_random_mode_draws_per_ship_inside_the_ranges():
    cfg = EnvConfig(sea={"mode": "random", "wind_speed_mps": [5.0, 15.0],
                         "current_speed_mps": [0.2, 0.8], "propeller_rps": [1.0, 1.925],
                         "seed": 5})
    env, _ = _roll(cfg, n=8)
    d = env.disturbances
    assert np.all((d.wind_nd * c.U_DES_MPS >= 5.0) & (d.wind_nd * c.U_DES_MPS <= 15.0))
    assert np.all((d.cur_nd * c.U_DES_MPS >= 0.2) & (d.cur_nd * c.U_DES_MPS <= 0.8))
    assert len(set(np.round(d.rps, 9))) == 8
    env2, _ = _roll(cfg, n=8)
    assert np.array_equal(env2.disturbances.wind_nd, d.wind_nd)   # seeded


@pytest.mark.parametrize("sea, field", [
    ({"mode": "stormy"}, "env.sea.mode"),
    ({"mode": "random", "wind_speed_mps": [10.0, 5.0]}, "env.sea"),
    ({"mode": "random", "current_speed_mps": [0.0, float("nan")]}, "env.sea.current_speed_mps"),
    ({"mode": "fixed", "sea_state": "bft11"}, "env.sea"),
    ({"mode": "fixed", "gusts": True}, "env.sea.gusts"),
])
def test_bad_sea_sections_are_refused_with_the_field_named(sea, field):
    with pytest.raises(ConfigError) as err:
        sea_config(sea)
    assert err.value.field.startswith(field)
