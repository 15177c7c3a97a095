"""The training MDP (training/envs/paper_mdp.py): gymnasium API, reward, termination, shared observation."""
import math
import warnings

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from training.envs.paper_mdp import BatchedShipEnv, EnvConfig, ShipWaypointEnv, paper_reward
from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.observation import ObservationSpec, build_observation
from kcs_drl_agent.policy import Actor
from kcs_sim.model import initial_state


def test_env_checker_passes():
    """gymnasium's checker finds the API sound; its only remarks are on the observation's
    bounds of +-inf, which are deliberate (the errors and distances have no bound)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        check_env(ShipWaypointEnv(), skip_render_check=True)
    remarks = [str(w.message) for w in caught]
    assert all('observation space m' in r and 'infinity' in r for r in remarks), remarks


def test_paper_reward_values():
    # eq. (5): on the path, pointing along it, at the goal: r1 = 1, r2 = 1, r3 = 0
    assert paper_reward(0.0, 0.0, 0.0) == pytest.approx(2.0)
    # d_c^2 = 12.5 ln 2: r1 = 0; |chi_e| = ln(1.3 / 0.3) / 10: r2 = 0; d_wp = 4: r3 = -1
    assert paper_reward(math.sqrt(12.5 * math.log(2.0)), math.log(1.3 / 0.3) / 10.0, 4.0) == \
        pytest.approx(-1.0)
    assert paper_reward(0.0, -0.2, 0.0) == paper_reward(0.0, 0.2, 0.0)


def test_goal_reached_terminates_with_bonus():
    env = ShipWaypointEnv()
    env.reset(seed=0, options={"goal_xy_L": (1.2, 0.0)})
    for _ in range(10):
        obs, rew, term, trunc, info = env.step(np.zeros(1, np.float32))
        if term or trunc:
            break
    assert term and not trunc and info["success"] and not info["missed"]
    assert info["distance_to_goal_L"] <= 0.5
    assert rew > 90.0            # +100 on top of a step reward of about 2


def test_missed_waypoint_terminates():
    env = ShipWaypointEnv()
    env.reset(seed=0, options={"goal_xy_L": (3.0, 1.0)})   # passes 1 L abeam: outside 0.5 L
    for _ in range(40):
        obs, rew, term, trunc, info = env.step(np.zeros(1, np.float32))
        if term or trunc:
            break
    assert term and not trunc and info["missed"] and not info["success"]
    assert info["state_nd"][3] > 3.0


def test_time_limit_is_truncation_not_termination():
    env = ShipWaypointEnv()
    env.reset(seed=0, options={"goal_xy_L": (-20.0, 0.0)})  # behind; straight ahead never ends
    n = 0
    while True:
        obs, rew, term, trunc, info = env.step(np.zeros(1, np.float32))
        n += 1
        if term or trunc:
            break
    assert n == 160 and trunc and not term


def test_random_goals_in_range_and_seeded():
    cfg = EnvConfig()
    a = BatchedShipEnv(cfg, 64, seed=3)
    b = BatchedShipEnv(cfg, 64, seed=3)
    a.reset()
    b.reset()
    d = np.hypot(a.goals[:, 0], a.goals[:, 1])
    assert np.all((d >= 8.0) & (d <= 28.0))
    np.testing.assert_array_equal(a.goals, b.goals)
    assert np.ptp(np.arctan2(a.goals[:, 1], a.goals[:, 0])) > 5.0   # bearings all round
    assert np.all(a.states[:, 0] == 1.0)


def test_batched_env_matches_single_env():
    cfg = EnvConfig(observation_scale=(4.0, math.pi, 20.0, 0.25))
    goals = np.array([[10.0, 5.0], [-8.0, 12.0], [0.0, -15.0]])
    batch = BatchedShipEnv(cfg, 3, seed=0, autoreset=False)
    singles = [ShipWaypointEnv(cfg) for _ in goals]
    for i, g in enumerate(goals):
        batch.reset_ship(i, g)
        singles[i].reset(seed=i, options={"goal_xy_L": g})
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = rng.uniform(-1, 1, 3)
        obs_b, rew_b, *_ = batch.step(a)
        for i, env in enumerate(singles):
            obs_s, rew_s, *_ = env.step(np.array([a[i]], np.float32))
            np.testing.assert_allclose(obs_b[i], obs_s, rtol=0, atol=1e-6)
            assert rew_b[i] == pytest.approx(rew_s, abs=1e-4)


def test_batched_resets_equal_resets_one_ship_at_a_time():
    """The autoreset observes all ended ships in one batch; each group's generator is drawn
    in the same order, so paths, states, observations and the generators' states are the
    ones of resetting ship by ship (in a random sea too: per-ship wind, current, rps)."""
    cfg = EnvConfig(observation_scale=(4.0, math.pi, 20.0, 0.25), episode_waypoints=3,
                    sea={"mode": "random", "wind_speed_mps": [0.0, 20.0], "seed": 3})
    a = BatchedShipEnv(cfg, 4, group_seeds=[5, 6], autoreset=False)
    b = BatchedShipEnv(cfg, 4, group_seeds=[5, 6], autoreset=False)
    rows = np.array([0, 2, 3, 5, 6])
    a.reset_ships(rows)
    for i in rows:
        b.reset_ship(int(i))
    assert a.obs[rows].any()
    np.testing.assert_array_equal(a.obs, b.obs)
    np.testing.assert_array_equal(a.states, b.states)
    for pa, pb in zip(a.paths, b.paths):
        np.testing.assert_array_equal(pa, pb)
    assert [r.bit_generator.state for r in a.rngs] == [r.bit_generator.state for r in b.rngs]
    for name in ("rest_L", "goals", "steps", "episode_return"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ("_start", "_end", "_cos", "_sin", "_length", "_radius", "n_waypoints",
                 "active_index"):
        np.testing.assert_array_equal(getattr(a.manager, name), getattr(b.manager, name),
                                      err_msg=name)
    np.testing.assert_array_equal(a.disturbances.wind_nd, b.disturbances.wind_nd)


def test_a_refused_path_leaves_the_ship_as_it_was():
    env = BatchedShipEnv(EnvConfig(), 2, seed=0, autoreset=False)
    env.reset()
    env.step(np.array([0.3, -0.2]))
    before = (env.states.copy(), env.obs.copy(), env.goals.copy(), env.steps.copy(),
              env.manager._end.copy())
    with pytest.raises(ValueError, match="not longer than the circle of acceptance"):
        env.reset_ship(1, np.array([[1.0, 0.0], [9.0, 0.0]]))     # 1 L inside a 2 L circle
    for x, y in zip(before, (env.states, env.obs, env.goals, env.steps, env.manager._end)):
        np.testing.assert_array_equal(x, y)


def test_env_and_controller_build_the_same_observation():
    spec = ObservationSpec(scale=(4.0, math.pi, 20.0, 0.25))
    cfg = EnvConfig(observation_scale=spec.scale)
    env = ShipWaypointEnv(cfg)
    goal = np.array([12.0, -7.0])
    env.reset(seed=0, options={"goal_xy_L": goal})
    for _ in range(5):
        obs, *_ = env.step(np.array([0.4], np.float32))
    state = env._core.states[0].copy()
    ctrl = DDPGController(Actor(4), spec)
    ctrl.reset(goal.reshape(1, 2), initial_state())
    assert ctrl.act(state, 0.3) is not None
    np.testing.assert_array_equal(ctrl.last_observation, obs)
    # and the builder scales the raw paper observation component by component
    raw = build_observation(2.0, 0.5, 10.0, 0.1, ObservationSpec())
    np.testing.assert_allclose(build_observation(2.0, 0.5, 10.0, 0.1, spec),
                               raw / np.array(spec.scale, dtype=np.float32), rtol=1e-6)


def test_penalty_options_lower_the_reward():
    base = BatchedShipEnv(EnvConfig(), 1, seed=0, autoreset=False)
    pen = BatchedShipEnv(EnvConfig(rudder_angle_penalty=1.0, rudder_change_penalty=1.0), 1,
                         seed=0, autoreset=False)
    base.reset()
    pen.reset()
    _, r0, *_ = base.step(np.array([0.5]))
    _, r1, *_ = pen.step(np.array([0.5]))
    assert r0[0] - r1[0] == pytest.approx(0.25 + 0.25, abs=1e-5)


def test_env_checkpoint_round_trip_continues_identically():
    cfg = EnvConfig()
    a = BatchedShipEnv(cfg, 4, seed=5)
    a.reset()
    for _ in range(20):
        a.step(np.full(4, 0.3))
    b = BatchedShipEnv(cfg, 4, seed=99)
    b.reset()
    b.load_state_dict(a.state_dict())
    for _ in range(200):     # crosses episode ends: same resets from the same generator state
        oa, ra, *_ = a.step(np.full(4, -0.2))
        ob, rb, *_ = b.step(np.full(4, -0.2))
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)


def test_actor_drives_batched_env_with_torch_tensors():
    env = BatchedShipEnv(EnvConfig(), 8, seed=0)
    obs = env.reset()
    a = Actor(4)(torch.from_numpy(obs))
    next_obs, rew, term, trunc, info = env.step(a.detach().numpy()[:, 0])
    assert next_obs.shape == (8, 4) and next_obs.dtype == np.float32
    assert rew.shape == (8,) and np.isfinite(rew).all()


def test_rich_observation_next_turn_and_multi_waypoint_episode():
    from kcs_drl_agent.observation import observe
    from kcs_guidance.waypoints import WaypointManager
    names = ("cross_track_error_L", "course_error_rad", "distance_to_waypoint_L",
             "yaw_rate_nd", "next_turn_rad")
    spec = ObservationSpec(scale=(1, 1, 1, 1, 1), names=names)
    wm = WaypointManager(2.0, 0.5)
    path = np.array([[10.0, 0.0], [10.0, 10.0]])     # north, then a right turn to east
    wm.reset(path, (0.0, 0.0))
    obs, err, _ = observe(wm, initial_state(), spec)
    assert obs.shape == (5,) and obs[4] == pytest.approx(math.pi / 2, abs=1e-6)
    s = initial_state(x_L=10.0, y_L=1.0, psi_rad=math.pi / 2)   # on the last segment
    obs, err, _ = observe(wm, s, spec)
    assert err.active_index == 1 and obs[4] == 0.0
    with pytest.raises(ValueError):
        ObservationSpec(scale=(1, 1, 1, 1, 1), names=names[:3] + ("next_turn_rad", "x"))
    # multi-waypoint episode: passing the first waypoint is not success
    cfg = EnvConfig(observation_names=names, observation_scale=(1, 1, 1, 1, 1),
                    episode_waypoints=2, max_steps=300)
    env = BatchedShipEnv(cfg, 1, seed=0, autoreset=False)
    env.reset_ship(0, np.array([[3.0, 0.0], [9.0, 0.0]]))
    ends = []
    for _ in range(40):
        _, rew, term, trunc, info = env.step(np.zeros(1))
        ends.append((env.states[0, 3], bool(info["success"][0])))
        if term[0]:
            break
    assert term[0] and info["success"][0] and env.states[0, 3] > 8.4
    assert not any(ok for x, ok in ends[:-1])


def test_batched_waypoint_manager_and_observation_match_the_scalar_ones():
    """The batched env's geometry (BatchedWaypointManager, observe_batch) is the scalar
    WaypointManager / observe on every ship: same switching, same errors, same observation."""
    from kcs_drl_agent.observation import EXTRA_NAMES, OBSERVATION_NAMES, Disturbance
    from kcs_drl_agent.observation import observe, observe_batch
    from kcs_guidance.waypoints import BatchedWaypointManager, WaypointManager
    from training.envs.paper_mdp import random_turning_path
    rng = np.random.default_rng(7)
    n = 12
    spec = ObservationSpec(scale=(1.0,) * 11, names=OBSERVATION_NAMES + EXTRA_NAMES)
    dist = Disturbance(wind_speed_nd=0.4, wind_to_rad=1.0)
    batched = BatchedWaypointManager(n, 2.0, 0.5)
    scalars = [WaypointManager(2.0, 0.5) for _ in range(n)]
    paths = [random_turning_path(rng, np.zeros(2), rng.uniform(-3, 3), int(rng.integers(1, 5)),
                                 5.0, 10.0, 60.0) for _ in range(n)]
    for i, p in enumerate(paths):
        batched.reset(i, p, (0.0, 0.0))
        scalars[i].reset(p, (0.0, 0.0))
    states = np.tile(initial_state(), (n, 1))
    switched = 0
    for step in range(60):                      # ships walk along their paths with noise
        for i, p in enumerate(paths):
            k = min(step // 6, len(p) - 1)
            states[i, 3:5] = p[k] * (step % 6) / 6 + rng.normal(0, 0.8, 2)
        states[:, 5] = rng.uniform(-3, 3, n)
        states[:, 6] = rng.uniform(-0.5, 0.5, n)
        obs_b, err_b, chi_b = observe_batch(batched, states, spec, None, dist)
        for i in range(n):
            obs_s, err_s, chi_s = observe(scalars[i], states[i], spec, dist)
            assert err_b["active_index"][i] == err_s.active_index
            assert err_b["finished"][i] == err_s.finished
            switched += int(err_s.switched)
            for key in ("cross_track_error_L", "along_track_L", "distance_to_waypoint_L",
                        "segment_length_L", "path_angle_rad"):
                assert err_b[key][i] == pytest.approx(getattr(err_s, key), abs=1e-12)
            assert chi_b[i] == pytest.approx(chi_s, abs=1e-12)
            np.testing.assert_allclose(obs_b[i], obs_s, rtol=1e-6, atol=1e-6)
    assert switched > 5                          # the switching rule was exercised


def test_step_leaves_the_observation_acted_on_untouched():
    """The trainer stores env.obs (as a tensor view) with the transition: a step must give a
    new observation array, not overwrite the one the agent acted on (autoresets included)."""
    env = BatchedShipEnv(EnvConfig(max_steps=3), 4, seed=0)
    env.reset()
    for _ in range(7):                          # crosses the time-limit resets
        before = env.obs
        kept = before.copy()
        env.step(np.full(4, 0.5))
        np.testing.assert_array_equal(before, kept)
        assert env.obs is not before
