"""TD3 and SAC on the stacked core (training/learners/twin_critic.py) and their trainer/config hooks."""
import math

import pytest
import torch

from training.learners.twin_critic import SACConfig, TD3Config, TwinCriticLearner, make_learner
from training.config import ConfigError, config_from_dict, load_config
from training.learners.ddpg import DDPGConfig
from training.train import REPO_ROOT, Trainer
from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.policy import Critic, _mlp
from training_kit import tiny_config


def _batch(k=2, b=32, o=4, seed=2):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(k, b, o, generator=g), torch.rand(k, b, 1, generator=g) * 2 - 1,
            torch.randn(k, b, 1, generator=g), torch.randn(k, b, o, generator=g),
            (torch.rand(k, b, 1, generator=g) > 0.8).float())


def _learner(alg, seeds=(0, 1), **core):
    return make_learner(alg, 4, DDPGConfig(learning_starts=0, **core), TD3Config(), SACConfig(),
                        seeds=list(seeds))


def _critic(lrn, params, j, k):
    c = Critic(4)
    lrn.critic_net.to_linear(params, j * lrn.k + k, c.net)
    return c


def _tiny(alg, total=480, seed=0):
    return tiny_config(f"{alg}_paper", total, seed)


def test_td3_defaults_are_the_papers():
    c = TD3Config()
    assert (c.policy_delay, c.target_noise, c.target_noise_clip) == (2, 0.2, 0.5)
    assert SACConfig().entropy_target == -1.0 and SACConfig().init_alpha == 1.0


def test_td3_target_is_the_min_of_twin_target_critics_with_clipped_noise():
    lrn = _learner("td3")
    lrn.algo.cfg = TD3Config(target_noise=5.0, target_noise_clip=0.3)   # noise mostly clipped
    lrn.target.flat.add_(0.05 * torch.randn(lrn.target.flat.shape))     # critics 1, 2 differ
    obs, act, rew, nobs, term = _batch()
    states = [g.get_state() for g in lrn.generators]
    a_next, noise = lrn.algo.target_action(lrn, nobs)
    assert noise.abs().max().item() == pytest.approx(0.3)               # clipped at c
    assert (noise.abs() == 0.3).float().mean() > 0.8
    for g, s in zip(lrn.generators, states):
        g.set_state(s)
    y = lrn.algo.target(lrn, rew, nobs, term)
    for k in range(2):
        mu = torch.tanh(lrn.actor_net.forward([p[k:k + 1] for p in lrn._ta], nobs[k:k + 1])[0][0])
        torch.testing.assert_close(a_next[k], (mu + noise[k]).clamp(-1, 1))
        q1 = _critic(lrn, lrn._tc, 0, k)(nobs[k], a_next[k])
        q2 = _critic(lrn, lrn._tc, 1, k)(nobs[k], a_next[k])
        assert (q1 != q2).all()
        expect = rew[k] + 0.97 * (1 - term[k]) * torch.minimum(q1, q2)
        torch.testing.assert_close(y[k], expect.detach(), rtol=1e-5, atol=1e-6)


def test_td3_actor_and_targets_update_only_every_policy_delay_steps():
    lrn = _learner("td3")
    lrn.algo.cfg = TD3Config(policy_delay=3)
    na = lrn._n_actor
    changed = []
    for _ in range(9):
        actor0, target0 = lrn.params.flat[:na].clone(), lrn.target.flat.clone()
        critic0 = lrn.params.flat[na:].clone()
        lrn.gradient_step(_batch())
        assert not torch.equal(critic0, lrn.params.flat[na:])          # critics every step
        a_moved = not torch.equal(actor0, lrn.params.flat[:na])
        assert a_moved == (not torch.equal(target0, lrn.target.flat))
        changed.append(a_moved)
    assert changed == [False, False, True] * 3
    assert lrn.actor_optimizer.steps == 3 and lrn.critic_optimizer.steps == 9


@pytest.mark.parametrize("alg", ["td3", "sac"])
def test_one_gradient_step_lowers_the_critic_loss_on_a_fixed_batch(alg):
    lrn = _learner(alg)
    batch = _batch()
    states = [g.get_state() for g in lrn.generators]
    before = lrn.critic_loss(batch)
    for g, s in zip(lrn.generators, states):     # the same target draws before and after
        g.set_state(s)
    lrn._critic_step(batch)
    for g, s in zip(lrn.generators, states):
        g.set_state(s)
    assert (lrn.critic_loss(batch) < before).all()


def _sac_autograd(lrn, batch, k, eps):
    """SAC's actor and temperature losses of seed k by autograd, with the learner's draws."""
    actor = _mlp(4, (64, 64), 2, "tanh")
    lrn.actor_net.to_linear(lrn._pa, k, actor)
    q1, q2 = _critic(lrn, lrn._pc, 0, k), _critic(lrn, lrn._pc, 1, k)
    log_alpha = lrn.params["log_alpha"][k].clone().requires_grad_(True)
    out = actor(batch[0][k])
    mu, log_std = out[:, :1], out[:, 1:].clamp(-20, 2)
    a = torch.tanh(mu + log_std.exp() * eps)
    logp = -0.5 * eps ** 2 - log_std - 0.5 * math.log(2 * math.pi) - torch.log(1 - a ** 2 + 1e-6)
    alpha = log_alpha.detach().exp()
    loss = (alpha * logp - torch.minimum(q1(batch[0][k], a), q2(batch[0][k], a))).mean()
    aloss = -(log_alpha * (logp.detach() - 1.0)).mean()
    return torch.autograd.grad(loss, list(actor.parameters())), \
        torch.autograd.grad(aloss, [log_alpha])[0], loss


@pytest.mark.parametrize("alg", ["td3", "sac"])
def test_actor_backward_matches_autograd(alg, monkeypatch):
    """The written-out vector-Jacobian products (tanh, Gaussian sample, log-prob, min of the
    twin critics) equal autograd's gradients of the same losses."""
    lrn = _learner(alg, actor_preact_penalty=0.01 if alg == "td3" else 0.0)
    lrn.params.flat.add_(0.1 * torch.randn(lrn.params.flat.shape))   # off the init, not saturated
    batch = _batch()
    monkeypatch.setattr(lrn.actor_optimizer, "step", lambda: None)
    if lrn.alpha_optimizer is not None:
        monkeypatch.setattr(lrn.alpha_optimizer, "step", lambda: None)
    states = [g.get_state() for g in lrn.generators]
    aloss, _ = lrn._actor_step(batch[0])
    for k in range(2):
        if alg == "sac":
            g = torch.Generator()
            g.set_state(states[k])
            eps = torch.randn((32, 1), generator=g)
            ga, g_alpha, loss = _sac_autograd(lrn, batch, k, eps)
            torch.testing.assert_close(lrn.grads["log_alpha"][k], g_alpha.detach())
        else:
            actor = lrn.actor_module(k)
            o = batch[0][k]
            p = actor.forward_preact(o)
            loss = -_critic(lrn, lrn._pc, 0, k)(o, torch.tanh(p)).mean() + 0.01 * p.pow(2).mean()
            ga = torch.autograd.grad(loss, list(actor.parameters()))
        ours = [lrn._ga[i][k].t() if i % 2 == 0 else lrn._ga[i][k, 0] for i in range(6)]
        for x, y in zip(ours, ga):
            torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-6)
        assert aloss[k].item() == pytest.approx(loss.item(), rel=1e-5)


def test_sac_temperature_moves_toward_the_target_entropy():
    """Entropy above the target (-1): alpha falls; far below it: alpha rises."""
    lrn = _learner("sac", seeds=(0,))
    batch = _batch(k=1)
    alphas = [lrn.alpha().item()]
    for _ in range(30):
        lrn.gradient_step(batch)
    alphas.append(lrn.alpha().item())
    assert alphas[1] < alphas[0]         # initial sigma ~ 1: entropy ~ 1.4 > -1
    low = _learner("sac", seeds=(0,))
    low.params["actor.2.b"][..., 1] = -6.0           # sigma ~ e^-6: entropy ~ -4.6 < -1
    a0 = low.alpha().item()
    for _ in range(30):
        low.gradient_step(batch)
    assert low.alpha().item() > a0


@pytest.mark.parametrize("alg", ["td3", "sac"])
def test_ensemble_seed_equals_the_seed_alone(alg):
    ens = _learner(alg, seeds=(3, 5))
    alone = _learner(alg, seeds=(5,))
    b = _batch(k=2)
    for _ in range(6):
        ens.gradient_step(b)
        alone.gradient_step(tuple(x[1:2] for x in b))
    assert torch.equal(ens.seed_state(1), alone.seed_state(0))


@pytest.mark.parametrize("alg", ["td3", "sac"])
def test_two_seeded_short_trainings_give_identical_weights_and_save_load(alg, tmp_path):
    a = Trainer(_tiny(alg, seed=3), tmp_path / "a", progress=False)
    a.run()
    b = Trainer(_tiny(alg, seed=3), tmp_path / "b", progress=False)
    b.run()
    assert isinstance(a.learner, TwinCriticLearner) and a.learner.gradient_steps_done > 30
    assert torch.equal(a.learner.seed_state(0), b.learner.seed_state(0))
    c = Trainer(_tiny(alg, seed=4), tmp_path / "c", progress=False)
    c.run()
    assert not torch.equal(a.learner.seed_state(0), c.learner.seed_state(0))
    ctrl = DDPGController.from_file(tmp_path / "a" / "policy_final")
    assert ctrl.metadata["algorithm"] == alg
    obs = torch.randn(50, a.cfg.env.observation_spec.size)
    ours, _ = a.learner.act(obs, explore=False)          # stacked kernels: last-bit differences
    with torch.no_grad():
        loaded = ctrl.actor(obs)
        assert torch.equal(loaded, a.learner.actor_module(0)(obs))      # save/load: identical
    torch.testing.assert_close(loaded, ours, rtol=0, atol=1e-6)


def test_unknown_algorithm_is_refused_with_the_field_named():
    with pytest.raises(ConfigError, match="algorithm"):
        config_from_dict({"algorithm": "ppo"})
    with pytest.raises(ConfigError, match="td3.policy_delay"):
        config_from_dict({"algorithm": "td3", "td3": {"policy_delay": 0}})
    with pytest.raises(ConfigError, match="sac.nope"):
        config_from_dict({"sac": {"nope": 1}})


@pytest.mark.parametrize("name", ["td3_paper", "sac_paper", "td3_anticipation",
                                  "sac_anticipation"])
def test_shipped_td3_sac_configs_load(name):
    cfg = load_config(REPO_ROOT / f"training/configs/{name}.yaml")
    assert cfg.algorithm == name.split("_")[0]
    assert cfg.td3 == TD3Config() and cfg.sac.entropy_target == -1.0


@pytest.mark.parametrize("alg", ["td3", "sac"])
def test_resume_gives_the_uninterrupted_result(alg, tmp_path):
    def cfg(total):
        c = _tiny(alg, total=total)
        c.checkpoint_interval_steps = 320
        return c
    full = Trainer(cfg(640), tmp_path / "full", progress=False)
    full.run()
    Trainer(cfg(320), tmp_path / "part", progress=False).run()
    second = Trainer(cfg(640), tmp_path / "part", progress=False)
    second.load_checkpoint()
    assert second.env_steps == 320
    second.run()
    assert torch.equal(full.learner.seed_state(0), second.learner.seed_state(0))


def test_a_ddpg_checkpoint_from_before_the_algorithm_field_still_resumes(tmp_path):
    from training.train import _check_same_config
    now = load_config(REPO_ROOT / "training/configs/ddpg_paper.yaml").to_dict()
    old = {k: v for k, v in now.items() if k not in ("algorithm", "td3", "sac")}
    _check_same_config(tmp_path / "c.pt", dict(old), now)            # accepted
    with pytest.raises(SystemExit, match="algorithm"):
        td3 = load_config(REPO_ROOT / "training/configs/td3_paper.yaml").to_dict()
        _check_same_config(tmp_path / "c.pt", dict(old), {**td3, "name": old["name"]})
