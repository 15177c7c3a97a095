"""The DDPG learner and trainer (training/learners/ddpg.py, training/train.py, training/config.py)."""
import math

import numpy as np
import pytest
import torch

from training.config import ConfigError, config_from_dict, load_config
from training.learners.ddpg import DDPGConfig, DDPGLearner, NonFiniteLossError, ReplayBuffer
from training.train import Trainer
from kcs_drl_agent.policy import Actor, Critic
from training_kit import tiny_config


def _tiny(total=480, seed=0, **over):
    cfg = tiny_config(total=total, seed=seed)
    for k, v in over.items():
        setattr(cfg, k, v)
    return cfg


def _weights(trainer, k=0):
    """Seed k's weights, targets and Adam moments."""
    return trainer.learner.seed_state(k)


def test_defaults_are_the_papers_table_1():
    d = DDPGConfig()
    assert (d.learning_rate, d.gamma, d.batch_size, d.tau, d.buffer_size) == \
        (8e-4, 0.97, 32, 0.02, 100_000)
    assert d.actor_hidden == (64, 64) and d.critic_hidden == (64, 64) and d.activation == "tanh"
    assert d.noise_sigma_rad == 0.0698 and d.train_every_transitions == 10
    assert d.noise_sigma_action == pytest.approx(0.0698 / math.radians(35.0))


def test_same_seed_same_result_other_seed_differs(tmp_path):
    a = Trainer(_tiny(seed=3), tmp_path / "a", progress=False)
    a.run()
    b = Trainer(_tiny(seed=3), tmp_path / "b", progress=False)
    b.run()
    c = Trainer(_tiny(seed=4), tmp_path / "c", progress=False)
    c.run()
    # "update frequency 10": one gradient step per 10 transitions once 64 are stored
    # (updates start in the batch that fills the buffer to 64, i.e. from 56 stored on)
    assert abs(a.learner.gradient_steps_done - (480 - 56) / 10) <= 1
    assert torch.equal(_weights(a), _weights(b))
    assert [r["critic_loss"] for r in a.rows] == [r["critic_loss"] for r in b.rows]
    assert not torch.equal(_weights(a), _weights(c))
    assert (tmp_path / "a" / "log.csv").read_text().count("\n") == 1 + 3
    assert (tmp_path / "a" / "returns_loss.png").stat().st_size > 1000
    assert (tmp_path / "a" / "policy_final.safetensors").is_file()


def test_resume_gives_the_uninterrupted_result(tmp_path):
    full = Trainer(_tiny(total=640, checkpoint_interval_steps=320), tmp_path / "full",
                   progress=False)
    full.run()
    first = Trainer(_tiny(total=320, checkpoint_interval_steps=320), tmp_path / "part",
                    progress=False)
    first.run()
    second = Trainer(_tiny(total=640, checkpoint_interval_steps=320), tmp_path / "part",
                     progress=False)
    second.load_checkpoint()
    assert second.env_steps == 320
    second.run()
    assert torch.equal(_weights(full), _weights(second))


def test_one_gradient_step_lowers_the_critic_loss_on_a_fixed_batch():
    torch.manual_seed(0)
    lrn = DDPGLearner(4, DDPGConfig(), seed=0)
    g = torch.Generator().manual_seed(1)
    obs = torch.randn(1, 32, 4, generator=g)
    batch = (obs, torch.rand(1, 32, 1, generator=g) * 2 - 1, obs[..., :1] * 3.0,
             torch.randn(1, 32, 4, generator=g), torch.zeros(1, 32, 1))
    before = lrn.critic_loss(batch).item()
    lrn.gradient_step(batch)
    after = lrn.critic_loss(batch).item()
    assert after < before


def test_explicit_backward_matches_autograd():
    """The stacked core's hand-written gradients equal autograd's on the same losses."""
    cfg = DDPGConfig(actor_preact_penalty=0.01)
    lrn = DDPGLearner(4, cfg, seeds=[0, 1])
    g = torch.Generator().manual_seed(2)
    obs = torch.randn(2, 32, 4, generator=g)
    batch = (obs, torch.rand(2, 32, 1, generator=g) * 2 - 1, torch.randn(2, 32, 1, generator=g),
             torch.randn(2, 32, 4, generator=g), (torch.rand(2, 32, 1, generator=g) > 0.8).float())
    closs, aloss, td, pre, a_pi, q_pi, ac, cc = lrn._losses(batch)
    lrn._backward(td, pre, a_pi, ac, cc)
    for k in range(2):
        actor = lrn.actor_module(k)
        critic = Critic(4)
        lrn.critic_net.to_linear(lrn._pc, k, critic.net)
        o, a, r, no, t = (x[k] for x in batch)
        with torch.no_grad():
            tgt_a = Actor(4)
            tgt_c = Critic(4)
            lrn.actor_net.to_linear(lrn._ta, k, tgt_a.net)
            lrn.critic_net.to_linear(lrn._tc, k, tgt_c.net)
            y = r + cfg.gamma * (1 - t) * tgt_c(no, tgt_a(no))
        cl = (critic(o, a) - y).pow(2).mean()
        p = actor.forward_preact(o)
        al = -critic(o, torch.tanh(p)).mean() + 0.01 * p.pow(2).mean()
        gc = torch.autograd.grad(cl, list(critic.parameters()))
        ga = torch.autograd.grad(al, list(actor.parameters()))
        ours_c = [lrn._gc[0][k].t(), lrn._gc[1][k, 0], lrn._gc[2][k].t(), lrn._gc[3][k, 0],
                  lrn._gc[4][k].t(), lrn._gc[5][k, 0]]
        ours_a = [lrn._ga[0][k].t(), lrn._ga[1][k, 0], lrn._ga[2][k].t(), lrn._ga[3][k, 0],
                  lrn._ga[4][k].t(), lrn._ga[5][k, 0]]
        for x, y_ in zip(ours_c + ours_a, list(gc) + list(ga)):
            torch.testing.assert_close(x, y_, rtol=1e-4, atol=1e-6)
        assert closs[k].item() == pytest.approx(cl.item(), rel=1e-5)
        assert aloss[k].item() == pytest.approx(al.item(), rel=1e-5)


def _short_episodes(cfg):
    cfg.env.max_steps = 15          # episodes that end within the short run
    return cfg


@pytest.mark.slow
def test_ensemble_seed_equals_the_seed_trained_alone(tmp_path):
    """K seeds on stacked networks: seed k's weights, targets and Adam moments are those of
    seed k trained alone, bit for bit, and each seed writes its own run folder."""
    ens = Trainer(_short_episodes(_tiny()), tmp_path / "ens", progress=False, seeds=[3, 5, 4])
    ens.run()
    for k, seed in enumerate([3, 5, 4]):
        alone = Trainer(_short_episodes(_tiny(seed=seed)), tmp_path / f"alone{seed}",
                        progress=False)
        alone.run()
        assert torch.equal(_weights(ens, k), _weights(alone))
        assert [r["critic_loss"] for r in ens.runs[k].rows] == \
            [r["critic_loss"] for r in alone.rows]
        # each seed is handed the episodes of its own ships (Trainer._record_episodes)
        episodes = [[r[c] for c in ("episodes", "return_mean100", "success_rate100")]
                    for r in ens.runs[k].rows]
        assert episodes[-1][0] > 0
        np.testing.assert_array_equal(episodes, [[r[c] for c in (
            "episodes", "return_mean100", "success_rate100")] for r in alone.rows])
        assert (tmp_path / "ens" / f"ddpg_paper_s{seed}" / "policy_final.safetensors").read_bytes() \
            == (tmp_path / f"alone{seed}" / "policy_final.safetensors").read_bytes()


def test_nan_loss_stops_with_a_clear_error():
    lrn = DDPGLearner(4, DDPGConfig(), seed=0)
    obs = torch.randn(1, 32, 4)
    bad = (obs, torch.zeros(1, 32, 1), torch.full((1, 32, 1), float("nan")), obs,
           torch.zeros(1, 32, 1))
    before = lrn.params.flat.clone()
    with pytest.raises(NonFiniteLossError, match="non-finite loss at gradient step 0"):
        lrn.gradient_step(bad)
    assert torch.equal(before, lrn.params.flat)


def test_nan_in_training_stops_the_run(tmp_path, monkeypatch):
    tr = Trainer(_tiny(total=800), tmp_path / "nan", progress=False)
    orig = tr.env.step

    def poisoned(actions):
        out = list(orig(actions))
        if tr.env_steps > 300:
            out[1] = out[1] * float("nan")
        return tuple(out)
    monkeypatch.setattr(tr.env, "step", poisoned)
    summary = tr.run()
    assert summary["status"] == "stopped_nan"
    assert "STOP: non-finite loss" in (tmp_path / "nan" / "train.log").read_text()
    assert not (tmp_path / "nan" / "policy_final.safetensors").exists()


def test_replay_buffer_is_fifo():
    buf = ReplayBuffer(5, 2)
    for k in range(7):
        buf.add(torch.full((1, 2), float(k)), torch.zeros(1, 1), torch.full((1,), float(k)),
                torch.zeros(1, 2), torch.zeros(1))
    assert buf.size == 5
    assert sorted(buf.reward[0, :, 0].tolist()) == [2.0, 3.0, 4.0, 5.0, 6.0]


def test_config_refuses_unknown_keys(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("ddpg:\n  learning_rat: 0.001\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: field 'ddpg.learning_rat': unknown key "
                                          r"\(allowed: learning_rate, "):
        load_config(p)
    with pytest.raises(ConfigError, match=r"field 'ddpg': DDPGConfig: invalid value.*gamma"):
        config_from_dict({"ddpg": {"gamma": 1.5}})
    with pytest.raises(ConfigError, match=r"field 'ddpg.batch_size': must be an integer, got 'x'"):
        config_from_dict({"ddpg": {"batch_size": "x"}})
    p.write_text("seed: 1\nseed: 2\n")
    with pytest.raises(ConfigError, match="duplicate key"):
        load_config(p)
