"""Imitation of the NMPC (training/imitation.py) and RL fine-tuning from the clone
(training/learners/warm_start.py): labels, fit, DAgger aggregation, the written policy, the
start of fine-tuning, config errors. Tiny sizes: a few seconds."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from kcs_common.config_io import ConfigError
from kcs_drl_agent.controller import DDPGController
from kcs_nmpc.nmpc import NMPCController
from kcs_sim.constants import RUDDER_LIMIT_RAD
from training import imitation as im
from training.config import load_config
from training.envs.paper_mdp import BatchedShipEnv

ROOT = Path(__file__).resolve().parents[2]
SMALL = {"seed": 3, "data": {"num_envs": 2, "states": 40, "noise_sigma_deg": 10.0, "seed": 77},
         "dagger": {"rounds": 1, "states_per_round": 20, "beta": 0.5, "noise_sigma_deg": 1.0},
         "fit": {"epochs": 2, "batch_size": 16}}


def _base():
    """sac_preview's training distribution with short episodes and one short validation path."""
    cfg = load_config(ROOT / "training" / "configs" / "sac_preview.yaml")
    val = dataclasses.replace(cfg.validation, n_paths=1, n_waypoints=2, segment_min_L=5.0,
                              segment_max_L=6.0, n_episodes=2)
    return dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, max_steps=60),
                               validation=val)


def _cfg(**data_overrides) -> im.ImitationConfig:
    raw = {**SMALL, "data": {**SMALL["data"], **data_overrides}}
    return im.config_from_dict(raw, "test", train=_base())


def _replay(cfg: im.ImitationConfig, round_index: int, data: im.Dataset, ship: int = 0) -> None:
    """Sail ship ``ship``'s recorded commands again beside a fresh NMPC: each recorded
    observation is the env's, each label the NMPC's decision there (given the held command)."""
    env = im.rollout_env(cfg, round_index)
    nmpc = NMPCController(cfg.expert)
    nmpc.reset(env.paths[ship], env.states[ship])
    rows = np.flatnonzero(data.episode == data.episode[ship])
    applied = np.zeros(env.n)
    for t in rows:
        assert np.array_equal(env.obs[ship], data.obs[t])
        want = nmpc.act(env.states[ship], env.cfg.dt_nd,
                        applied_command_rad=float(env.last_command_rad[ship]))
        assert data.label[t] == pytest.approx(want / RUDDER_LIMIT_RAD, abs=1e-12)
        applied[:] = data.applied[t - ship + np.arange(env.n)]   # the batch's row of step t
        env.step(applied)


def test_labels_are_the_nmpc_decisions_at_the_visited_states_not_the_noisy_commands():
    cfg = _cfg()
    data, stats = im.collect(cfg, 0, 24, noise_sigma_deg=10.0)
    assert len(data) == 24 and stats["expert_share"] == 1.0
    assert np.abs(data.applied - data.label).max() > 0.05     # the noise moved the ship
    assert np.abs(data.label).max() <= 1.0
    _replay(cfg, 0, data)


def test_behaviour_cloning_fits_a_small_dataset_and_is_seeded():
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((600, 22)).astype(np.float32)
    label = np.tanh(obs @ rng.standard_normal(22) * 0.3)
    data = im.Dataset(obs, label, label, np.zeros((600, 7)), np.repeat(np.arange(20), 30),
                      np.zeros(600, np.int16))
    fit = im.FitSection(epochs=40, batch_size=32, learning_rate=3e-3, validation_fraction=0.2)
    actor, figs = im.fit_actor(data, fit, _base(), seed=1)
    assert figs["validation_states"] == 120                  # 4 of 20 episodes, whole
    assert figs["validation_mse"] < 0.1 * label.var()
    again, _ = im.fit_actor(data, fit, _base(), seed=1)
    for a, b in zip(actor.state_dict().values(), again.state_dict().values()):
        assert torch.equal(a, b)


def test_a_dagger_round_adds_states_the_learner_visits_labelled_by_the_expert():
    cfg = _cfg()
    learner = im.new_actor(cfg.train, cfg.train.env.observation_spec.size, seed=5)
    first, _ = im.collect(cfg, 0, 10, noise_sigma_deg=0.0)
    added, stats = im.collect(cfg, 1, 16, policy=learner, beta=0.0)
    assert stats["expert_share"] == 0.0
    with torch.no_grad():
        drove = learner(torch.from_numpy(added.obs)).numpy()[:, 0]
    np.testing.assert_allclose(added.applied, drove, atol=1e-7)     # the learner drove
    assert np.abs(added.label - added.applied).max() > 1e-3
    _replay(cfg, 1, added)                                           # the expert labelled
    both = first.extend(added)
    assert len(both) == 26 and set(both.round.tolist()) == {0, 1}
    assert not set(first.episode.tolist()) & set(added.episode.tolist())


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[im.ImitationConfig, Path, dict]:
    cfg = _cfg()
    out = tmp_path_factory.mktemp("imitation")
    summary = im.run_imitation(cfg, out, log=lambda _text: None)
    return cfg, out, summary


def test_the_written_policy_loads_and_acts_on_the_observation_the_env_builds(run):
    cfg, out, summary = run
    assert [r["round"] for r in summary["rounds"]] == [0, 1]
    assert summary["dataset_states"] == 60 and (out / "dataset.npz").is_file()
    assert (out / "policy_best.json").is_file() and "best_qualifies" in summary
    ctrl = DDPGController.from_file(out / "policy_final.json")
    meta = ctrl.metadata
    assert meta["observation"]["kind"] == "preview" and meta["imitation"]["seed"] == 3
    assert len(meta["imitation"]["rounds"]) == 2 and "rms_cte_L" in meta["training"]["validation"]
    env = BatchedShipEnv(cfg.train.env, 1, seed=11, autoreset=False)
    env.reset()
    ctrl.reset(env.paths[0], env.states[0])
    for _ in range(25):
        delta = ctrl.act(env.states[0], cfg.train.env.dt_nd)
        np.testing.assert_allclose(ctrl.last_observation, env.obs[0], atol=1e-6)
        with torch.no_grad():
            a = float(ctrl.actor(torch.from_numpy(env.obs[:1]))[0, 0])
        assert delta == pytest.approx(a * RUDDER_LIMIT_RAD, abs=1e-6)   # float32 actor
        env.step(np.array([delta / RUDDER_LIMIT_RAD]))


@pytest.mark.parametrize("algorithm", ["sac", "ddpg"])
def test_fine_tuning_starts_from_the_cloned_actor_and_holds_it_while_the_critic_warms_up(
        run, tmp_path, algorithm):
    from training.train import Trainer
    cfg, out, _ = run
    base = _base()
    ddpg = dataclasses.replace(base.ddpg, init_actor=str(out / "policy_final.json"),
                               actor_warmup_steps=2, batch_size=8, learning_starts=0)
    trainer = Trainer(dataclasses.replace(base, algorithm=algorithm, num_envs=4, ddpg=ddpg),
                      tmp_path, progress=False)
    clone = DDPGController.from_file(out / "policy_final.json").actor
    obs = torch.from_numpy(trainer.env.obs)
    a0, _ = trainer.learner.act(obs, explore=False)
    with torch.no_grad():
        np.testing.assert_allclose(a0.numpy(), clone(obs).numpy(), atol=1e-6)
    for _ in range(3):
        trainer.collect()
    held = trainer.learner.actor_module(0).state_dict()
    for _ in range(2):                                   # the warm-up: critic only
        trainer.learner.gradient_step()
    for k, v in trainer.learner.actor_module(0).state_dict().items():
        assert torch.equal(v, held[k]), k
    trainer.learner.gradient_step()                      # then the actor moves
    assert not torch.equal(trainer.learner.actor_module(0).net[0].weight, held["net.0.weight"])


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("change, field", [({"dagger": {"beta": 2.0}}, "dagger.beta"),
                                           ({"expert": {"horizon": 3}}, "expert.horizon"),
                                           ({"expert": {"horizon_steps": 0}},
                                            "expert.horizon_steps"),
                                           ({"base_config": "no/such.yaml"}, "base_config")])
def test_a_bad_imitation_config_exits_2_naming_the_field(tmp_path, capsys, change, field):
    assert im.main(["--config", str(_write(tmp_path, change))]) == 2
    assert f"field '{field}'" in capsys.readouterr().err


def test_rollout_seeds_never_reach_the_heldout_suite():
    with pytest.raises(ConfigError, match="data.seed"):
        _cfg(seed=9_100_001 - 1 - im.SEED_STRIDE * SMALL["seed"])   # round 1 of seed 3


def test_a_missing_init_actor_exits_2_naming_the_field(tmp_path, capsys):
    from training import train
    data = yaml.safe_load((ROOT / "training/configs/sac_preview_from_bc.yaml").read_text())
    data["ddpg"]["init_actor"] = str(tmp_path / "none.json")
    rc = train.main(["--config", str(_write(tmp_path, data)), "--run-dir",
                     str(tmp_path / "run"), "--no-progress"])
    assert rc == 2 and "field 'ddpg.init_actor'" in capsys.readouterr().err


def test_a_checkpoint_from_before_the_fine_tuning_options_still_resumes(tmp_path):
    from training.train import _check_same_config
    now = load_config(ROOT / "training/configs/sac_preview.yaml").to_dict()
    old = {**now, "ddpg": {k: v for k, v in now["ddpg"].items()
                           if k not in ("init_actor", "actor_warmup_steps")}}
    _check_same_config(tmp_path / "c.pt", old, now)                     # accepted


def test_each_seed_of_a_group_sails_its_own_rollouts_and_starts_from_its_own_clone(run, tmp_path):
    from training.train import Trainer
    cfg, out, _ = run
    seeds = {k: im.rollout_seeds(im.config_from_dict({**SMALL, "seed": k}, "t", train=_base()), 1)
             for k in (0, 3)}
    assert seeds[0] == (78, 78 + im.SEA_SEED_OFFSET) and seeds[3] == (378, 378 + im.SEA_SEED_OFFSET)
    for k, name in ((0, "policy_round0"), (1, "policy_round1")):      # two different clones
        for ext in (".json", ".safetensors"):
            (tmp_path / f"clone_s{k}{ext}").write_bytes((out / f"{name}{ext}").read_bytes())
    base = _base()
    ddpg = dataclasses.replace(base.ddpg, init_actor=str(tmp_path / "clone_s{seed}.json"))
    trainer = Trainer(dataclasses.replace(base, num_envs=2, ddpg=ddpg), tmp_path / "runs",
                      progress=False, seeds=[0, 1])
    obs = torch.from_numpy(trainer.env.obs[:1])
    with torch.no_grad():
        for k in (0, 1):
            clone = DDPGController.from_file(tmp_path / f"clone_s{k}.json").actor
            np.testing.assert_allclose(trainer.learner.actor_module(k)(obs),
                                       clone(obs), atol=1e-6)
    assert len(trainer.init_actor["weights_sha256"]) == 2
