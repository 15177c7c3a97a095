"""TD3 and SAC on the stacked-network core, beside DDPG (training/learners/ddpg.py).

One learner, :class:`TwinCriticLearner`, holds what the two share with DDPG: the replay buffer
(:class:`training.learners.ddpg.ReplayBuffer`, K seeds side by side), the stacked networks
(:class:`training.learners.stacked.StackedMLP`: the actor, and the twin critics as ONE stack of 2K
networks, critic j of seed k at index j K + k), one flat parameter store with Adam per part
(:class:`training.learners.stacked.FlatAdam` on the actor, critic and temperature slices), the Polyak
update (one ``lerp_`` kernel) and the explicit backward (no autograd). The update loop
(:meth:`TwinCriticLearner.gradient_step`) is the same for both algorithms:

1. ``algo.target(lrn, rew, nobs, term)``: the TD target of both critics;
2. the critic step (both critics regress on it; loss = sum of the two mean squared errors);
3. if ``algo.update_actor_now(step)``: the actor step through the (updated) critics:
   ``algo.policy_action`` (action from the actor output), ``algo.actor_q_grad``
   (dL/dQ of the critics that the actor loss reads) and ``algo.actor_out_grad`` (dL/d actor
   output, the vector-Jacobian products of tanh, the Gaussian sample and the log-probability
   written out), then the temperature step (SAC) and the soft target update of
   ``algo.target_part``.

The algorithms' differences are those small named pieces:

- :class:`TD3` (Fujimoto, van Hoof, Meger 2018): target = r + gamma (1 - d) min_j Q'_j(s', a'),
  a' = clip(tanh(mu'(s')) + clip(N(0, sigma~), -c, c), -1, 1) (target policy smoothing); the
  actor (loss -Q_1(s, mu(s))) and all targets are updated every ``policy_delay`` critic
  updates. Exploration: Gaussian noise of ``ddpg.noise_sigma_rad`` (the paper: 0.1 of the
  largest action).
- :class:`SAC` (Haarnoja et al. 2018, "Soft actor-critic algorithms and applications"):
  actor output (mu, log sigma), a = tanh(mu + sigma eps), eps ~ N(0, 1) (reparameterised);
  log pi(a|s) = log N(eps) - log sigma - log(1 - a^2 + 1e-6) (the tanh correction, SB3's
  epsilon); target = r + gamma (1 - d) (min_j Q'_j(s', a') - alpha log pi(a'|s')), a' ~ pi(s');
  actor loss alpha log pi(a|s) - min_j Q_j(s, a); temperature loss
  -log(alpha) (log pi + H_target) with H_target = -dim(action) = -1; critic targets updated
  every step (no actor target). Deterministic action: tanh(mu).

The order inside one step follows SB3 and the papers (critic first, then the actor against
the updated critic); DDPG's fused step (training/learners/ddpg.py) is left as it is, bit for bit.
A saved policy is the deterministic actor as a :class:`kcs_drl_agent.policy.Actor` (for SAC
the mean head), so ``DDPGController.from_file`` loads TD3 and SAC policies unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import torch

from kcs_drl_agent.policy import Actor, Critic, _mlp
from training.learners.ddpg import (DDPGConfig, DDPGLearner, NonFiniteLossError, ReplayBuffer,
                           SampledBatch, _STAT_NAMES, randn_rows)
from training.learners.stacked import (ActorCriticViews, FlatAdam, ParamStore, StackedMLP,
                              clip_grad_norm_per_seed)

ALGORITHMS = ("ddpg", "td3", "sac")


@dataclass
class TD3Config:
    """TD3's own pieces; defaults are Fujimoto et al. 2018 (section 5 / Appendix C)."""

    policy_delay: int = 2              # critic updates per actor (and target) update
    target_noise: float = 0.2          # sigma~ of the target policy smoothing [normalised action]
    target_noise_clip: float = 0.5     # c, the clip of that noise [normalised action]

    def __post_init__(self) -> None:
        bad = [k for k, ok in {"policy_delay": self.policy_delay >= 1,
                               "target_noise": self.target_noise >= 0,
                               "target_noise_clip": self.target_noise_clip >= 0}.items()
               if not ok]
        if bad:
            raise ValueError(f"{bad[0]}: invalid value (TD3Config)")


@dataclass
class SACConfig:
    """SAC's own pieces; defaults are Haarnoja et al. 2018 (automatic temperature)."""

    init_alpha: float = 1.0                  # initial temperature (SB3's and CleanRL's 1.0)
    target_entropy: Optional[float] = None   # None: -dim(action) = -1
    alpha_learning_rate: Optional[float] = None  # None: the core's learning_rate
    log_std_min: float = -20.0               # clamp of the actor's log sigma (SB3)
    log_std_max: float = 2.0

    def __post_init__(self) -> None:
        if not (self.init_alpha > 0 and math.isfinite(self.init_alpha)):
            raise ValueError("init_alpha: must be positive (SACConfig)")
        if self.alpha_learning_rate is not None and not self.alpha_learning_rate > 0:
            raise ValueError("alpha_learning_rate: must be positive (SACConfig)")
        if not self.log_std_min < self.log_std_max:
            raise ValueError("log_std_min: must be below log_std_max (SACConfig)")

    @property
    def entropy_target(self) -> float:
        return -1.0 if self.target_entropy is None else float(self.target_entropy)


def _randn(lrn: "TwinCriticLearner", shape: tuple[int, ...]) -> torch.Tensor:
    """(K, *shape) standard normal draws, seed k's from its own generator."""
    return randn_rows(shape, lrn.generators)


class TD3:
    """TD3's pieces (see the module docstring)."""

    name = "td3"
    actor_outputs = 1
    target_part = "all"          # actor and critic targets, on actor steps only

    def __init__(self, cfg: TD3Config):
        self.cfg = cfg

    def update_actor_now(self, step: int) -> bool:
        """The actor and the targets follow every ``policy_delay``-th critic update."""
        return (step + 1) % self.cfg.policy_delay == 0

    def update_target_now(self, step: int) -> bool:
        return self.update_actor_now(step)

    def explore(self, lrn: "TwinCriticLearner", out: torch.Tensor, explore: bool
                ) -> torch.Tensor:
        a = torch.tanh(out)
        c = lrn.cfg
        if explore and c.noise_sigma_rad > 0:
            a = a + (c.noise_mu_rad / c.action_scale_rad
                     + c.noise_sigma_action * _randn(lrn, tuple(a.shape[1:])))
            a = a.clamp_(-1.0, 1.0)
        return a

    def target_action(self, lrn: "TwinCriticLearner", nobs: torch.Tensor
                      ) -> tuple[torch.Tensor, torch.Tensor]:
        """(a', the clipped noise): a' = clip(tanh(mu'(s')) + clip(sigma~ N, -c, c), -1, 1)."""
        c = self.cfg
        noise = (_randn(lrn, tuple(nobs.shape[1:2]) + (1,)) * c.target_noise).clamp_(
            -c.target_noise_clip, c.target_noise_clip)
        mu = torch.tanh(lrn.actor_net.forward(lrn._ta, nobs)[0])
        return (mu + noise).clamp_(-1.0, 1.0), noise

    def target(self, lrn: "TwinCriticLearner", rew, nobs, term) -> torch.Tensor:
        """r + gamma (1 - d) min(Q'_1, Q'_2)(s', a'), (K, B, 1)."""
        a_next, _ = self.target_action(lrn, nobs)
        q1, q2 = lrn.twin_q(lrn._tc, nobs, a_next)
        return rew + lrn.cfg.gamma * (1.0 - term) * torch.minimum(q1, q2)

    def policy_action(self, lrn, out: torch.Tensor) -> tuple[torch.Tensor, Any]:
        a = torch.tanh(out)
        return a, a

    def actor_q_grad(self, q1, q2, b: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """dL/dQ_1, dL/dQ_2 of L = -mean Q_1(s, mu(s)), and the Q the loss reads."""
        return torch.full_like(q1, -1.0 / b), torch.zeros_like(q2), q1

    def actor_out_grad(self, lrn, out, a, dq_da, b: int) -> tuple[torch.Tensor, torch.Tensor]:
        """dL/d preact (through tanh) and the loss term beyond -Q (the pre-tanh penalty)."""
        g = torch.addcmul(dq_da, dq_da, a * a, value=-1.0)
        extra = torch.zeros(out.shape[0], 1)
        w = lrn.cfg.actor_preact_penalty
        if w > 0:
            g = g.add_(out, alpha=2.0 * w / b)
            extra = w * out.square().mean(dim=1)
        return g, extra

    def after_actor(self, lrn, aux) -> None:
        """No temperature in TD3."""


class SAC:
    """SAC's pieces (see the module docstring)."""

    name = "sac"
    actor_outputs = 2
    target_part = "critic"       # critic targets only, every step

    def __init__(self, cfg: SACConfig):
        self.cfg = cfg

    def update_actor_now(self, step: int) -> bool:
        return True

    def update_target_now(self, step: int) -> bool:
        return True

    def _log_std(self, out: torch.Tensor) -> torch.Tensor:
        return out[..., 1:2].clamp(self.cfg.log_std_min, self.cfg.log_std_max)

    def sample(self, lrn, out: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """a = tanh(mu + sigma eps), log pi(a|s), eps, sigma; each (K, B, 1)."""
        mu, log_std = out[..., :1], self._log_std(out)
        std = log_std.exp()
        eps = _randn(lrn, tuple(mu.shape[1:]))
        a = torch.tanh(mu + std * eps)
        logp = (-0.5 * eps.square() - log_std - 0.5 * math.log(2 * math.pi)
                - torch.log(1.0 - a.square() + 1e-6))
        return a, logp, eps, std

    def explore(self, lrn, out: torch.Tensor, explore: bool) -> torch.Tensor:
        return self.sample(lrn, out)[0] if explore else torch.tanh(out[..., :1])

    def target(self, lrn: "TwinCriticLearner", rew, nobs, term) -> torch.Tensor:
        """r + gamma (1 - d) (min(Q'_1, Q'_2)(s', a') - alpha log pi(a'|s')), a' ~ pi(s')."""
        a_next, logp, _, _ = self.sample(lrn, lrn.actor_net.forward(lrn._pa, nobs)[0])
        q1, q2 = lrn.twin_q(lrn._tc, nobs, a_next)
        soft = torch.minimum(q1, q2) - lrn.alpha().view(-1, 1, 1) * logp
        return rew + lrn.cfg.gamma * (1.0 - term) * soft

    def policy_action(self, lrn, out: torch.Tensor) -> tuple[torch.Tensor, Any]:
        a, logp, eps, std = self.sample(lrn, out)
        return a, (a, logp, eps, std)

    def actor_q_grad(self, q1, q2, b: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """dL/dQ_j of L = -mean min(Q_1, Q_2): -1/B on the smaller one per sample."""
        first = (q1 <= q2).to(q1.dtype)
        return -first / b, (first - 1.0) / b, torch.minimum(q1, q2)

    def actor_out_grad(self, lrn, out, aux, dq_da, b: int) -> tuple[torch.Tensor, torch.Tensor]:
        """dL/d(mu, log sigma) of L = mean(alpha log pi - min Q) (vector-Jacobian products):
        u = mu + sigma eps, a = tanh u, da/du = 1 - a^2;
        d(-log(1 - a^2 + 1e-6))/du = 2 a (1 - a^2) / (1 - a^2 + 1e-6);
        dL/du = (alpha / B) that + dL/da (1 - a^2) (``dq_da``: dL/da of the -min Q term);
        dL/dmu = dL/du; dL/dlog sigma = dL/du sigma eps - alpha / B (0 where clamped).
        (``ddpg.actor_preact_penalty`` is not applied to SAC.)"""
        a, logp, eps, std = aux
        alpha = lrn.alpha().view(-1, 1, 1)
        one_m = 1.0 - a.square()
        gu = (alpha / b) * 2.0 * a * one_m / (one_m + 1e-6) + dq_da * one_m
        raw = out[..., 1:2]
        inside = ((raw >= self.cfg.log_std_min) & (raw <= self.cfg.log_std_max)).to(out.dtype)
        g_ls = (gu * std * eps - alpha / b) * inside
        extra = (alpha * logp).mean(dim=1)
        return torch.cat([gu, g_ls], dim=2), extra

    def after_actor(self, lrn, aux) -> None:
        """Temperature gradient d/dlog alpha of -log alpha mean(log pi + H_target)."""
        logp = aux[1]
        lrn.grads["log_alpha"].copy_(-(logp + self.cfg.entropy_target).mean(dim=1,
                                                                           keepdim=True))
        lrn.alpha_optimizer.step()


def make_algorithm(name: str, td3: TD3Config, sac: SACConfig):
    """The algorithm object of ``name`` (td3, sac); DDPG has its own learner."""
    if name == "td3":
        return TD3(td3)
    if name == "sac":
        return SAC(sac)
    raise ValueError(f"algorithm: unknown algorithm {name!r} (one of {', '.join(ALGORITHMS)})")


def make_learner(algorithm: str, obs_size: int, core: DDPGConfig,
                 td3: Optional[TD3Config] = None, sac: Optional[SACConfig] = None,
                 seeds: Sequence[int] = (0,)):
    """The learner of ``algorithm`` for K = len(seeds) seeds: DDPGLearner (unchanged) or
    TwinCriticLearner with TD3 / SAC."""
    if algorithm == "ddpg":
        return DDPGLearner(obs_size, core, seeds=seeds)
    algo = make_algorithm(algorithm, td3 or TD3Config(), sac or SACConfig())
    return TwinCriticLearner(obs_size, core, algo, seeds=seeds)


class TwinCriticLearner(ActorCriticViews):
    """K independent TD3 or SAC learners (one per seed) on stacked networks.

    Same interface as :class:`training.learners.ddpg.DDPGLearner` (act, gradient_step, buffer,
    actor_module, pop_stats, state_dict, seed_state), so the Trainer runs either. Seed k is
    initialised as a lone learner of ``seeds[k]``: ``torch.manual_seed(seed)``, then the actor,
    critic 1, critic 2 constructed in that order; it has its own generator (batches,
    exploration, target noise / Gaussian samples), buffer and Adam moments.
    """

    def __init__(self, obs_size: int, cfg: DDPGConfig, algo, seeds: Sequence[int] = (0,)):
        self.cfg, self.algo = cfg, algo
        self.obs_size = o = int(obs_size)
        self.seeds = [int(s) for s in seeds]
        self.k = k = len(self.seeds)
        self.actor_net = StackedMLP("actor", (o, *cfg.actor_hidden, algo.actor_outputs), k,
                                    cfg.activation)
        self.critic_net = StackedMLP("critic", (o + 1, *cfg.critic_hidden, 1), 2 * k,
                                     cfg.activation)
        shapes = {**self.actor_net.shapes(), **self.critic_net.shapes()}
        self._n_actor = sum(math.prod(s) for s in self.actor_net.shapes().values())
        self._n_nets = sum(math.prod(s) for s in shapes.values())
        if algo.name == "sac":
            shapes["log_alpha"] = (k, 1, 1)
        self.params = ParamStore(shapes)
        self.grads = self.params.like()
        self.target = self.params.like()
        self._bind()
        self._init_weights()
        self.target.flat.copy_(self.params.flat)
        self._make_optimizers()
        self.generators = [torch.Generator().manual_seed(s) for s in self.seeds]
        self.buffer = ReplayBuffer(cfg.buffer_size, o, k)
        self._batch = SampledBatch(k, cfg.batch_size, o)
        self.gradient_steps_done = 0
        self._acc = torch.zeros(k, len(_STAT_NAMES))
        self._acc_count = 0
        self._actor_count = 0

    def _init_weights(self) -> None:
        c, o = self.cfg, self.obs_size
        for i, s in enumerate(self.seeds):
            torch.manual_seed(s)
            actor = _mlp(o, c.actor_hidden, self.algo.actor_outputs, c.activation)
            critics = [Critic(o, c.critic_hidden, c.activation) for _ in range(2)]
            self.actor_net.load_linear(self._pa, i, actor)
            for j, critic in enumerate(critics):
                self.critic_net.load_linear(self._pc, j * self.k + i, critic.net)
        if self.algo.name == "sac":
            self.params["log_alpha"].fill_(math.log(self.algo.cfg.init_alpha))

    def _make_optimizers(self) -> None:
        """Adam on the actor, the critics and (SAC) the temperature, slices of one store."""
        na, nn_ = self._n_actor, self._n_nets
        p, g, lr = self.params.flat, self.grads.flat, self.cfg.learning_rate
        self.actor_optimizer = FlatAdam(p[:na], g[:na], lr)
        self.critic_optimizer = FlatAdam(p[na:nn_], g[na:nn_], lr)
        self.alpha_optimizer = None
        if self.algo.name == "sac":
            alr = self.algo.cfg.alpha_learning_rate or lr
            self.alpha_optimizer = FlatAdam(p[nn_:], g[nn_:], alr)
        part = slice(0, nn_) if self.algo.target_part == "all" else slice(na, nn_)
        self._target_slice = (self.target.flat[part], self.params.flat[part])

    def alpha(self) -> torch.Tensor:
        """SAC's temperature per seed (K,)."""
        return self.params["log_alpha"].view(-1).exp()

    def twin_q(self, params: list[torch.Tensor], obs: torch.Tensor, act: torch.Tensor
               ) -> tuple[torch.Tensor, torch.Tensor]:
        """Q_1, Q_2 (each (K, B, 1)) of the critic stack ``params`` at (obs, act)."""
        x = torch.cat([obs, act], dim=2)
        q = self.critic_net.forward(params, torch.cat([x, x], dim=0))[0]
        return q[:self.k], q[self.k:]

    def actor_module(self, k: int = 0) -> Actor:
        """Seed k's deterministic actor (SAC: the mean head) as a policy.Actor (a copy)."""
        c = self.cfg
        actor = Actor(self.obs_size, c.actor_hidden, c.activation, c.action_scale_rad)
        params = list(self._pa)
        params[-2], params[-1] = params[-2][..., :1], params[-1][..., :1]
        self.actor_net.to_linear(params, k, actor.net)
        return actor

    @property
    def actor(self) -> Actor:
        return self.actor_module(0)

    def seed_state(self, k: int) -> torch.Tensor:
        """Seed k's weights, targets and Adam moments, one flat vector (tests)."""
        opts = self._optimizers()
        flats = (self.params.flat, self.target.flat, torch.cat([o.exp_avg for o in opts]),
                 torch.cat([o.exp_avg_sq for o in opts]))
        vecs = []
        for f in flats:
            for name, v in self.params.views_of(f).items():
                vecs.append(v[[k, self.k + k]].flatten() if name.startswith("critic")
                            else v[k].flatten())
        return torch.cat(vecs)

    def _optimizers(self) -> list[FlatAdam]:
        return [o for o in (self.actor_optimizer, self.critic_optimizer, self.alpha_optimizer)
                if o is not None]

    # -- acting ---------------------------------------------------------------------------
    @torch.inference_mode()
    def act(self, obs: torch.Tensor, explore: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised actions (K n, 1) for observations (K n, obs_size) (seed-major): TD3
        with Gaussian noise, SAC sampled from its policy (deterministic: tanh of the mean)
        when ``explore``; and the pre-tanh (mean) output."""
        out, _ = self.actor_net.forward(self._pa, obs.reshape(self.k, -1, self.obs_size))
        a = self.algo.explore(self, out, explore)
        return a.reshape(-1, 1), out[..., :1].reshape(-1, 1)

    # -- learning -------------------------------------------------------------------------
    def critic_loss(self, batch) -> torch.Tensor:
        """Sum over the two critics of the mean squared TD error, per seed (K,)."""
        obs, act, rew, nobs, term = batch
        y = self.algo.target(self, rew, nobs, term)
        q1, q2 = self.twin_q(self._pc, obs, act)
        return ((q1 - y).square().mean(dim=1) + (q2 - y).square().mean(dim=1)).view(-1)

    def _check(self, loss: torch.Tensor, what: str) -> None:
        if not bool(torch.isfinite(loss).all()):
            ok = torch.isfinite(loss).view(-1).tolist()
            bad = [s for s, good in zip(self.seeds, ok) if not good]
            raise NonFiniteLossError(
                f"non-finite {what} loss at gradient step {self.gradient_steps_done} "
                f"(seed(s) {bad}): {loss.view(-1).tolist()} (weights left as before this step)")

    def _critic_step(self, batch) -> tuple[torch.Tensor, torch.Tensor]:
        """Both critics regress on the algorithm's target; one Adam step. (loss, mean Q)."""
        obs, act, rew, nobs, term = batch
        b = obs.shape[1]
        y = self.algo.target(self, rew, nobs, term)
        x = torch.cat([obs, act], dim=2)
        q, cache = self.critic_net.forward(self._pc, torch.cat([x, x], dim=0))
        td = q - torch.cat([y, y], dim=0)
        closs = td.square().mean(dim=1)
        closs = closs[:self.k] + closs[self.k:]
        self._check(closs, "critic")
        self.critic_net.backward(self._pc, cache, td * (2.0 / b), self._gc)
        if self.cfg.grad_clip_norm > 0:
            clip_grad_norm_per_seed(self._gc, self.cfg.grad_clip_norm)
        self.critic_optimizer.step()
        return closs, q[:self.k].mean(dim=1)

    def _actor_step(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The actor against the current critics; the algorithm's temperature step after.
        Returns (actor loss, the actor's pre-tanh mean output)."""
        b = obs.shape[1]
        out, a_cache = self.actor_net.forward(self._pa, obs)
        a, aux = self.algo.policy_action(self, out)
        x = torch.cat([obs, a], dim=2)
        q, c_cache = self.critic_net.forward(self._pc, torch.cat([x, x], dim=0))
        g1, g2, q_used = self.algo.actor_q_grad(q[:self.k], q[self.k:], b)
        da = self.critic_net.backward(self._pc, c_cache, torch.cat([g1, g2], dim=0), None,
                                      input_rows=slice(None),
                                      input_cols=slice(self.obs_size, self.obs_size + 1))
        g_out, extra = self.algo.actor_out_grad(self, out, aux, da[:self.k] + da[self.k:], b)
        aloss = extra - q_used.mean(dim=1)
        self._check(aloss, "actor")
        self.actor_net.backward(self._pa, a_cache, g_out, self._ga)
        if self.cfg.grad_clip_norm > 0:
            clip_grad_norm_per_seed(self._ga, self.cfg.grad_clip_norm)
        self.actor_optimizer.step()
        self.algo.after_actor(self, aux)
        return aloss, out[..., :1]

    @torch.inference_mode()
    def gradient_step(self, batch=None) -> None:
        """One update of every seed: critics; actor and temperature when
        ``algo.update_actor_now``; soft target update when ``algo.update_target_now``."""
        if batch is None:
            batch = self.buffer.sample(self.cfg.batch_size, self.generators, out=self._batch)
        step = self.gradient_steps_done
        closs, q_mean = self._critic_step(batch)
        self._acc[:, 0:1] += closs
        self._acc[:, 2:3] += q_mean
        # the critic warm-up (ddpg.actor_warmup_steps) holds the actor and SAC's temperature;
        # the targets go on as scheduled
        if self.algo.update_actor_now(step) and step >= self.cfg.actor_warmup_steps:
            aloss, pre = self._actor_step(batch[0])
            pa = pre.abs()
            self._acc[:, 1:2] += aloss
            self._acc[:, 3:4] += pa.mean(dim=1)
            self._acc[:, 4:5] += (pa > 2.65).float().mean(dim=1)
            self._actor_count += 1
        if self.algo.update_target_now(step):
            tgt, src = self._target_slice
            tgt.lerp_(src, self.cfg.tau)
        self._acc_count += 1
        self.gradient_steps_done += 1

    def pop_stats(self) -> list[dict[str, float]]:
        """Per seed: mean diagnostics since the last call (actor ones over actor steps)."""
        if not bool(torch.isfinite(self._acc).all()):
            raise NonFiniteLossError(f"non-finite loss before step {self.gradient_steps_done}")
        n, na = max(self._acc_count, 1), max(self._actor_count, 1)
        out = []
        for row in self._acc.tolist():
            m = {key: v / (n if i in (0, 2) else na)
                 for i, (key, v) in enumerate(zip(_STAT_NAMES, row))}
            m["gradient_steps"] = float(self.gradient_steps_done)
            out.append(m)
        self._acc.zero_()
        self._acc_count = self._actor_count = 0
        return out

    def check_finite(self) -> None:
        if not bool(torch.isfinite(self._acc).all()):
            raise NonFiniteLossError(f"non-finite loss before step {self.gradient_steps_done}")

    # -- checkpoint -------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "algorithm": self.algo.name, "seeds": list(self.seeds),
            "params": self.params.flat.clone(), "target": self.target.flat.clone(),
            "optimizers": [o.state_dict() for o in self._optimizers()],
            "generators": [g.get_state() for g in self.generators],
            "buffer": self.buffer.state_dict(), "gradient_steps_done": self.gradient_steps_done,
        }

    def load_state_dict(self, sd: dict[str, Any]) -> None:
        if list(sd["seeds"]) != self.seeds or sd.get("algorithm") != self.algo.name:
            raise ValueError(f"checkpoint holds {sd.get('algorithm')} seeds {list(sd['seeds'])},"
                             f" not {self.algo.name} {self.seeds}")
        self.params.flat.copy_(sd["params"])
        self.target.flat.copy_(sd["target"])
        for o, osd in zip(self._optimizers(), sd["optimizers"]):
            o.load_state_dict(osd)
        for g, state in zip(self.generators, sd["generators"]):
            g.set_state(state)
        self.buffer.load_state_dict(sd["buffer"])
        self.gradient_steps_done = int(sd["gradient_steps_done"])
