"""The DDPG learner and trainer (training/ddpg.py, training/train.py, training/config.py)."""
import math

import pytest
import torch

from training.config import ConfigError, config_from_dict, load_config
from training.ddpg import DDPGConfig, DDPGLearner, NonFiniteLossError, ReplayBuffer
from training.train import REPO_ROOT, Trainer


def _tiny(total=480, seed=0, **over):
    cfg = load_config(REPO_ROOT / "training/configs/ddpg_paper.yaml")
    cfg.seed = seed
    cfg.total_steps = total
    cfg.num_envs = 8
    cfg.log_interval_steps = 160
    cfg.checkpoint_interval_steps = 0
    cfg.validation.start_after_steps = 10 ** 9
    cfg.ddpg.learning_starts = 64
    for k, v in over.items():
        setattr(cfg, k, v)
    return cfg


def _weights(trainer):
    return torch.cat([p.detach().flatten() for p in trainer.learner.actor.parameters()]
                     + [p.detach().flatten() for p in trainer.learner.critic.parameters()])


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
    obs = torch.randn(32, 4, generator=g)
    batch = (obs, torch.rand(32, 1, generator=g) * 2 - 1, obs[:, :1] * 3.0,
             torch.randn(32, 4, generator=g), torch.zeros(32, 1))
    before = lrn.critic_loss(batch).item()
    lrn.gradient_step(batch)
    after = lrn.critic_loss(batch).item()
    assert after < before


def test_nan_loss_stops_with_a_clear_error():
    lrn = DDPGLearner(4, DDPGConfig(), seed=0)
    obs = torch.randn(32, 4)
    bad = (obs, torch.zeros(32, 1), torch.full((32, 1), float("nan")), obs, torch.zeros(32, 1))
    before = [p.detach().clone() for p in lrn.critic.parameters()]
    with pytest.raises(NonFiniteLossError, match="non-finite loss at gradient step 0"):
        lrn.gradient_step(bad)
    assert all(torch.equal(a, b) for a, b in zip(before, lrn.critic.parameters()))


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
    assert sorted(buf.reward[:, 0].tolist()) == [2.0, 3.0, 4.0, 5.0, 6.0]


def test_config_refuses_unknown_keys(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("ddpg:\n  learning_rat: 0.001\n")
    with pytest.raises(ConfigError, match=r"bad.yaml \[ddpg\].*learning_rat"):
        load_config(p)
    with pytest.raises(ConfigError, match="gamma"):
        config_from_dict({"ddpg": {"gamma": 1.5}})
