"""Lean DDPG learner (Lillicrap et al. 2015) for the KCS path-following MDP.

Pieces: :class:`DDPGConfig` (the paper's Table I as defaults), :class:`ReplayBuffer`
(preallocated torch tensors, FIFO), :class:`DDPGLearner` (actor, critic, targets, Adam,
one fused gradient step, Polyak update, checkpoint state).

Normalised actions: the actor outputs a in [-1, 1]; the rudder command is a * 35 deg. The
paper's exploration noise sigma = 0.0698 rad is converted to these units
(sigma_a = 0.0698 / radians(35) = 0.114).

"Update frequency 10" (Table I) is read as: one gradient step (critic + actor + soft target
update) per 10 transitions stored, i.e. ``train_every_transitions = 10`` and
``gradient_steps = 1``. With a batched environment of N ships the learner runs
N * k / 10 gradient steps after every k batched steps, the same ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np
import torch

from kcs_drl_agent.policy import Actor, Critic
from training.learners.stacked import (ActorCriticViews, FlatAdam, ParamStore,
                              StackedMLP, clip_grad_norm_per_seed)


@dataclass
class DDPGConfig:
    """Learner hyper-parameters; defaults are the paper's Table I (section 4.5)."""

    learning_rate: float = 8e-4          # Adam, actor and critic
    actor_hidden: tuple[int, ...] = (64, 64)
    critic_hidden: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    gamma: float = 0.97
    batch_size: int = 32
    noise_sigma_rad: float = 0.0698      # Gaussian exploration noise on the rudder command
    noise_mu_rad: float = 0.0
    train_every_transitions: int = 10    # "update frequency 10": 1 gradient step / 10 transitions
    gradient_steps: int = 1              # gradient steps per update (paper: 1, read above)
    tau: float = 0.02                    # soft (Polyak) target update factor
    buffer_size: int = 100_000           # FIFO replay
    learning_starts: int = 1_000         # transitions stored before the first update (not in
    #                                      the paper; SB3 uses 100)
    actor_preact_penalty: float = 0.0    # weight of mean(preact^2) in the actor loss (not in
    #                                      the paper; keeps tanh out of saturation)
    grad_clip_norm: float = 0.0          # 0 = no clipping (paper: none)
    action_scale_rad: float = math.radians(35.0)
    # fine-tuning (not in the paper; training/learners/warm_start.py): a policy file (.json)
    # the actor starts from, e.g. a behaviour-cloned one ("" = the seeded random actor), and
    # the gradient steps that train only the critic before the actor moves
    init_actor: str = ""
    actor_warmup_steps: int = 0

    def __post_init__(self) -> None:
        self.actor_hidden = tuple(int(h) for h in self.actor_hidden)
        self.critic_hidden = tuple(int(h) for h in self.critic_hidden)
        checks = {
            "learning_rate": self.learning_rate > 0, "gamma": 0 <= self.gamma < 1,
            "batch_size": self.batch_size >= 1, "tau": 0 < self.tau <= 1,
            "buffer_size": self.buffer_size >= self.batch_size,
            "train_every_transitions": self.train_every_transitions >= 1,
            "gradient_steps": self.gradient_steps >= 1,
            "noise_sigma_rad": self.noise_sigma_rad >= 0,
            "actor_preact_penalty": self.actor_preact_penalty >= 0,
            "learning_starts": self.learning_starts >= 0,
            "actor_warmup_steps": self.actor_warmup_steps >= 0,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"DDPGConfig: invalid value for {bad}")

    @property
    def noise_sigma_action(self) -> float:
        """Exploration noise standard deviation in normalised action units."""
        return self.noise_sigma_rad / self.action_scale_rad


ArrayLike = Union[torch.Tensor, np.ndarray]


def _numpy(x: ArrayLike) -> np.ndarray:
    """A CPU tensor's numpy view (no copy), or the array."""
    return x.numpy() if isinstance(x, torch.Tensor) else np.asarray(x)


class ReplayBuffer:
    """FIFO replay of (obs, action, reward, next_obs, terminated), K seeds side by side.

    One preallocated tensor ``data`` (K, capacity, 2 obs_size + 3), each row
    [obs, action, reward, next_obs, terminated]; seed k's buffer is ``data[k]`` (its own FIFO,
    all K filled in step). ``terminated`` is 1 only for true terminal states (goal reached,
    waypoint missed); a time-limit truncation is stored with terminated = 0 and its real next
    observation, so the target bootstraps through it.
    """

    def __init__(self, capacity: int, obs_size: int, k: int = 1):
        self.capacity = int(capacity)
        self.obs_size = o = int(obs_size)
        self.k = int(k)
        self.data = torch.zeros(self.k, self.capacity, 2 * o + 3)
        self.obs = self.data[..., :o]
        self.action = self.data[..., o:o + 1]
        self.reward = self.data[..., o + 1:o + 2]
        self.next_obs = self.data[..., o + 2:2 * o + 2]
        self.terminated = self.data[..., 2 * o + 2:]
        self.pos = 0
        self.size = 0
        self._offsets = (torch.arange(self.k) * self.capacity).view(-1, 1)
        self._rows = self.data.view(-1, self.data.shape[2])

    def add(self, obs: ArrayLike, action: ArrayLike, reward: ArrayLike, next_obs: ArrayLike,
            terminated: ArrayLike) -> None:
        """Append K n transitions (first dimension K n, seed-major), overwriting the oldest.
        Each argument a CPU tensor or a numpy array (obs (K n, obs_size), the others K n
        values). The row is assembled by numpy, one call, and copied in by one torch op: per
        batched ship step that is some 10 small torch ops fewer than a torch ``cat``."""
        cols = [_numpy(x) for x in (obs, action, reward, next_obs, terminated)]
        kn = cols[0].shape[0]
        n = kn // self.k
        row = torch.from_numpy(np.concatenate([c.reshape(kn, -1) for c in cols], axis=1,
                                              dtype=np.float32)).view(self.k, n, -1)
        if self.pos + n <= self.capacity:
            self.data[:, self.pos:self.pos + n] = row
        else:
            self.data[:, (torch.arange(n) + self.pos) % self.capacity] = row
        self.pos = int((self.pos + n) % self.capacity)
        self.size = int(min(self.size + n, self.capacity))

    def sample(self, batch_size: int, generators: Sequence[torch.Generator],
               out: Optional["SampledBatch"] = None):
        """(obs, action, reward, next_obs, terminated), each (K, batch, .); seed k's rows drawn
        uniformly from its own buffer with its own generator. ``out``: a :class:`SampledBatch`
        to draw into (its tensors are overwritten by the next draw; a learner reuses one, which
        saves an allocation and the column views per step); None: a fresh one."""
        if out is None or out.shape != (self.k, batch_size, self.obs_size):
            out = SampledBatch(self.k, batch_size, self.obs_size)
        for row, g in zip(out.draw_rows, generators):     # = torch.randint(0, size, (batch,), g)
            row.random_(0, self.size, generator=g)
        index = out.draws.view(-1)
        if self.k > 1:
            index = torch.add(out.draws, self._offsets, out=out.index.view(self.k, -1)).view(-1)
        torch.index_select(self._rows, 0, index, out=out.rows)
        return out.columns

    def state_dict(self) -> dict[str, Any]:
        return {"data": self.data[:, :self.size].clone(), "pos": self.pos, "size": self.size}

    def load_state_dict(self, sd: dict[str, Any]) -> None:
        n = int(sd["size"])
        self.data[:, :n] = sd["data"]
        self.pos, self.size = int(sd["pos"]), n


class SampledBatch:
    """A replay sample's storage, reusable: ``rows`` (K batch, 2 obs_size + 3) as gathered
    from the buffer, ``columns`` the five (K, batch, .) views of it, ``draws`` (K, batch) the
    row numbers drawn per seed."""

    def __init__(self, k: int, batch_size: int, obs_size: int):
        o = obs_size
        self.shape = (k, batch_size, obs_size)
        self.draws = torch.empty((k, batch_size), dtype=torch.int64)
        self.draw_rows = list(self.draws)
        self.index = torch.empty(k * batch_size, dtype=torch.int64)
        self.rows = torch.empty(k * batch_size, 2 * o + 3)
        d = self.rows.view(k, batch_size, -1)
        self.columns = (d[..., :o], d[..., o:o + 1], d[..., o + 1:o + 2], d[..., o + 2:2 * o + 2],
                        d[..., 2 * o + 2:])
        self.state_action = d[..., :o + 1]      # [obs, action]: adjacent in a replay row


def randn_rows(shape: tuple[int, ...], generators: Sequence[torch.Generator],
               pool: Optional[dict] = None) -> torch.Tensor:
    """(K, *shape) standard normal draws, row k from ``generators[k]``: row k equals
    ``torch.randn(shape, generator=generators[k])`` (each row drawn in place, no stack copy).
    ``pool``: a dict keeping one tensor per shape to draw into again (the caller must not hold
    a draw past the next one of that shape); None: a fresh tensor."""
    drawn = None if pool is None else pool.get(shape)
    if drawn is None:
        out = torch.empty((len(generators), *shape))
        drawn = (out, list(out))
        if pool is not None:
            pool[shape] = drawn
    out, rows = drawn
    for row, g in zip(rows, generators):
        row.normal_(generator=g)
    return out


class NonFiniteLossError(FloatingPointError):
    """A critic or actor loss became NaN/inf; training stops instead of carrying on."""


_STAT_NAMES = ("critic_loss", "actor_loss", "q_mean", "actor_preact_abs", "actor_saturated_frac")


class _Constants:
    """A learner's scalar operands as float32 0-dim tensors: an op given a Python float wraps
    it in a tensor each call (about 2 us at these sizes); the kernels read both as the same
    float32 value, so the results are the same bits."""

    def __init__(self, cfg: DDPGConfig):
        def t(x: float) -> torch.Tensor:
            return torch.tensor(float(x), dtype=torch.float32)
        self.one = t(1.0)
        self.gamma = t(cfg.gamma)
        self.two_over_batch = t(2.0 / cfg.batch_size)
        self.noise_mu = t(cfg.noise_mu_rad / cfg.action_scale_rad)
        self.noise_sigma = t(cfg.noise_sigma_action)


def _means(q_pi: torch.Tensor, pre: torch.Tensor, dim: int = 1) -> list[torch.Tensor]:
    """Mean Q(s, mu(s)), mean |pre-tanh| and the share of |tanh| > 0.99 (|pre| > 2.65) over
    the batch dimension ``dim`` (kept, size 1)."""
    pa = pre.abs()
    means = [q_pi.mean(dim=dim), pa.mean(dim=dim), (pa > 2.65).float().mean(dim=dim)]
    return means if dim == 1 else [m.unsqueeze(dim) for m in means]


class StepStats:
    """Per-seed diagnostics of the gradient steps since the last reset, in the means of
    ``_STAT_NAMES``: each step writes one row (one ``cat``: critic loss, actor loss, the B
    values Q(s, mu(s)) and the B pre-tanh outputs); the per-step means and their running sums
    are taken in blocks, when ``chunk`` rows have gathered or the sums are read, in the same
    float32 order as a per-step reduction would (so the logged figures do not depend on the
    block size)."""

    def __init__(self, k: int, batch_size: int, chunk: int = 256):
        self.k, self.batch_size = k, batch_size
        self._rows = torch.empty(chunk, k, 2 + 2 * batch_size)
        self._slots = list(self._rows)
        self._n = 0                      # rows written since the last fold
        self._sums = torch.zeros(k, len(_STAT_NAMES))
        self._pending: Optional[torch.Tensor] = None   # this step's means, other batch sizes
        self.count = 0                   # steps counted since the last reset

    def row(self, closs: torch.Tensor, aloss: torch.Tensor, q_pi: torch.Tensor,
            pre: torch.Tensor) -> torch.Tensor:
        """Record this step ((K, 1), (K, 1), (K, B, 1), (K, B, 1)), counted once :meth:`commit`
        is called; returns a (K, >= 2) tensor whose first two columns are the losses."""
        if q_pi.shape[1] != self.batch_size:         # a caller's batch of another size
            self._fold()                             # (keeps the sums in step order)
            self._pending = torch.cat([closs, aloss] + _means(q_pi, pre), dim=1)
            return self._pending
        self._pending = None
        slot = self._slots[self._n]
        torch.cat([closs, aloss, q_pi.view(self.k, -1), pre.view(self.k, -1)], dim=1, out=slot)
        return slot

    def commit(self) -> None:
        """Count the step last recorded."""
        self.count += 1
        if self._pending is not None:
            self._sums += self._pending
            self._pending = None
            return
        self._n += 1
        if self._n == len(self._slots):
            self._fold()

    def _fold(self) -> None:
        if self._n == 0:
            return
        b = self.batch_size
        r = self._rows[:self._n]
        per_step = torch.cat([r[..., 0:2]] + _means(r[..., 2:2 + b], r[..., 2 + b:], dim=2),
                             dim=2)
        for step in per_step:            # in step order, as the old per-step sums
            self._sums += step
        self._n = 0

    def sums(self) -> torch.Tensor:
        """(K, len(_STAT_NAMES)) sums over the counted steps."""
        self._fold()
        return self._sums

    def reset(self) -> None:
        self._fold()
        self._sums.zero_()
        self.count = 0


class DDPGLearner(ActorCriticViews):
    """K independent DDPG learners (one per seed) on stacked networks; K = 1 is one seed.

    Seed k has its own actor, critic, targets, Adam moments, replay buffer and generator
    (exploration noise and batch sampling), initialised exactly as a lone learner of seed
    ``seeds[k]`` (``torch.manual_seed(seed)`` then ``Actor``/``Critic`` construction), so
    seed k of an ensemble trains as that seed alone would (tests/unit/test_ddpg.py checks it).

    One gradient step, per seed: critic TD loss and actor loss -Q(s, mu(s)) (+ optional
    penalty on the actor's pre-tanh output) on the same batch, each back-propagated into its
    own network only (one critic pass over [(s, a); (s, mu(s))]), then one Adam step over all
    parameters and one soft target update. (The actor's loss therefore sees the critic of
    before this step's critic update; SB3 and CleanRL apply the two updates one after the
    other. The fused form halves the work; it is the same algorithm up to that one-step lag.)
    """

    def __init__(self, obs_size: int, cfg: DDPGConfig, seed: int = 0,
                 seeds: Optional[Sequence[int]] = None):
        self.cfg = cfg
        self.obs_size = o = int(obs_size)
        self.seeds = [int(seed)] if seeds is None else [int(s) for s in seeds]
        self.k = k = len(self.seeds)
        self.actor_net = StackedMLP("actor", (o, *cfg.actor_hidden, 1), k, cfg.activation)
        self.critic_net = StackedMLP("critic", (o + 1, *cfg.critic_hidden, 1), k,
                                     cfg.activation)
        self.params = ParamStore({**self.actor_net.shapes(), **self.critic_net.shapes()})
        self.grads = self.params.like()
        self.target = self.params.like()
        self._bind()
        for i, s in enumerate(self.seeds):
            torch.manual_seed(s)
            actor, critic = self._modules()
            self.actor_net.load_linear(self._pa, i, actor.net)
            self.critic_net.load_linear(self._pc, i, critic.net)
        self.target.flat.copy_(self.params.flat)
        self.optimizer = FlatAdam(self.params.flat, self.grads.flat, cfg.learning_rate)
        self.generators = [torch.Generator().manual_seed(s) for s in self.seeds]
        self.buffer = ReplayBuffer(cfg.buffer_size, o, k)
        self.gradient_steps_done = 0
        self._stats = StepStats(k, cfg.batch_size)
        self._batch = SampledBatch(k, cfg.batch_size, o)
        self._noise: dict = {}
        self._consts = _Constants(cfg)
        b = cfg.batch_size
        # dL/dQ of the critic pass [(s, a); (s, mu(s))]: 2 td / B (written each step), then
        # -1 / B, the actor loss -mean Q(s, mu(s)) (fixed)
        self._dq = torch.cat([torch.zeros(k, b, 1), torch.full((k, b, 1), -1.0 / b)], dim=1)
        self._dq_td = self._dq[:, :b]

    def _modules(self) -> tuple[Actor, Critic]:
        c = self.cfg
        return (Actor(self.obs_size, c.actor_hidden, c.activation, c.action_scale_rad),
                Critic(self.obs_size, c.critic_hidden, c.activation))

    def actor_module(self, k: int = 0) -> Actor:
        """Seed k's actor as a :class:`kcs_drl_agent.policy.Actor` (a copy, for inference)."""
        actor = Actor(self.obs_size, self.cfg.actor_hidden, self.cfg.activation,
                      self.cfg.action_scale_rad)
        self.actor_net.to_linear(self._pa, k, actor.net)
        return actor

    def seed_state(self, k: int) -> torch.Tensor:
        """Seed k's online and target weights and Adam moments, one flat vector (tests)."""
        flats = (self.params.flat, self.target.flat, self.optimizer.exp_avg,
                 self.optimizer.exp_avg_sq)
        return torch.cat([v[k].flatten() for f in flats
                          for v in self.params.views_of(f).values()])

    @property
    def actor(self) -> Actor:
        """Seed 0's actor (a copy); see :meth:`actor_module`."""
        return self.actor_module(0)

    # -- acting ---------------------------------------------------------------------------
    @torch.inference_mode()
    def act(self, obs: torch.Tensor, explore: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised actions (K n, 1) for observations (K n, obs_size) (seed-major) with
        optional Gaussian noise, and the pre-tanh output."""
        c = self.cfg
        x = obs.reshape(self.k, -1, self.obs_size)
        pre, _ = self.actor_net.forward(self._pa, x)
        a = torch.tanh(pre)
        if explore and c.noise_sigma_rad > 0:
            noise = randn_rows(tuple(a.shape[1:]), self.generators, self._noise)
            k = self._consts
            a = a + (k.noise_mu + k.noise_sigma * noise)
            a = a.clamp_(-1.0, 1.0)
        return a.reshape(-1, 1), pre.reshape(-1, 1)

    # -- learning -------------------------------------------------------------------------
    def td_target(self, rew: torch.Tensor, nobs: torch.Tensor, term: torch.Tensor
                  ) -> torch.Tensor:
        """r + gamma (1 - terminated) Q'(s', mu'(s')), (K, B, 1)."""
        a_next = torch.tanh(self.actor_net.forward(self._ta, nobs)[0])
        q_next = self.critic_net.forward(self._tc, torch.cat([nobs, a_next], dim=2))[0]
        k = self._consts
        return rew + k.gamma * (k.one - term) * q_next

    def critic_loss(self, batch) -> torch.Tensor:
        """Mean squared TD error per seed (K,) on a batch of (K, B, .) tensors."""
        obs, act, rew, nobs, term = batch
        q = self.critic_net.forward(self._pc, torch.cat([obs, act], dim=2))[0]
        return (q - self.td_target(rew, nobs, term)).square().mean(dim=1).view(-1)

    def _losses(self, batch):
        """Forward passes and losses; everything the backward pass needs."""
        cfg = self.cfg
        obs, act, rew, nobs, term = batch
        b = obs.shape[1]
        y = self.td_target(rew, nobs, term)
        pre, a_cache = self.actor_net.forward(self._pa, obs)
        a_pi = torch.tanh(pre)
        sa = self._batch.state_action if obs is self._batch.columns[0] else \
            torch.cat([obs, act], dim=2)
        x2 = torch.cat([sa, torch.cat([obs, a_pi], dim=2)], dim=1)
        q2, c_cache = self.critic_net.forward(self._pc, x2)
        td = q2[:, :b] - y
        closs = td.square().mean(dim=1)          # (K, 1)
        q_pi = q2[:, b:]
        aloss = -q_pi.mean(dim=1)
        if cfg.actor_preact_penalty > 0:
            aloss = aloss + cfg.actor_preact_penalty * pre.square().mean(dim=1)
        return closs, aloss, td, pre, a_pi, q_pi, a_cache, c_cache

    def _backward(self, td, pre, a_pi, a_cache, c_cache) -> None:
        """Critic weights from the TD rows; actor weights through dQ/da of the mu(s) rows."""
        cfg = self.cfg
        b = td.shape[1]
        if b == self.cfg.batch_size:
            gq = self._dq
            torch.mul(td, self._consts.two_over_batch, out=self._dq_td)
        else:                                   # a batch of another size, given by a caller
            gq = torch.cat([td * (2.0 / b), torch.full_like(td, -1.0 / b)], dim=1)
        da = self.critic_net.backward(self._pc, c_cache, gq, self._gc, weight_rows=slice(0, b),
                                      input_rows=slice(b, 2 * b),
                                      input_cols=slice(self.obs_size, self.obs_size + 1))
        gpre = torch.addcmul(da, da, a_pi * a_pi, value=-1.0)          # through tanh
        if cfg.actor_preact_penalty > 0:
            gpre = gpre.add_(pre, alpha=2.0 * cfg.actor_preact_penalty / b)
        self.actor_net.backward(self._pa, a_cache, gpre, self._ga)
        if cfg.grad_clip_norm > 0:
            clip_grad_norm_per_seed(self._gc, cfg.grad_clip_norm)
            clip_grad_norm_per_seed(self._ga, cfg.grad_clip_norm)

    @torch.inference_mode()
    def gradient_step(self, batch=None) -> None:
        """One DDPG update of every seed (see the class docstring); raises NonFiniteLossError
        (weights left as before this step) when a loss of any seed is NaN/inf. ``batch``:
        (obs, action, reward, next_obs, terminated), each (K, B, .); None: drawn from the
        buffer."""
        cfg = self.cfg
        if batch is None:
            batch = self.buffer.sample(cfg.batch_size, self.generators, out=self._batch)
        closs, aloss, td, pre, a_pi, q_pi, a_cache, c_cache = self._losses(batch)
        row = self._stats.row(closs, aloss, q_pi, pre)
        # one sum for the check: finite iff every loss is, short of an overflow of the sum
        if not math.isfinite(float(row[:, :2].sum())) and not bool(row[:, :2].isfinite().all()):
            ok = (closs + aloss).isfinite().view(-1).tolist()
            bad = [s for s, good in zip(self.seeds, ok) if not good]
            raise NonFiniteLossError(
                f"non-finite loss at gradient step {self.gradient_steps_done} (seed(s) {bad}): "
                f"critic {closs.view(-1).tolist()}, actor {aloss.view(-1).tolist()} "
                "(weights left as before this step)")
        self._backward(td, pre, a_pi, a_cache, c_cache)
        if self.gradient_steps_done < cfg.actor_warmup_steps:
            # critic warm-up: with zero gradients from the start the actor's Adam moments stay
            # zero, so its weights do not move at all
            for g in self._ga:
                g.zero_()
        self.optimizer.step()
        # Polyak averaging, target <- target + tau (online - target), one kernel for all
        self.target.flat.lerp_(self.params.flat, cfg.tau)
        self._stats.commit()
        self.gradient_steps_done += 1

    def check_finite(self) -> None:
        """Raise NonFiniteLossError if a loss since the last stats reset was NaN/inf."""
        sums = self._stats.sums()
        if not bool(torch.isfinite(sums).all()):
            raise NonFiniteLossError(
                f"non-finite loss within the last {self._stats.count} gradient steps "
                f"(before step {self.gradient_steps_done}): "
                + ", ".join(f"{k}={v}" for k, v in zip(_STAT_NAMES, sums.t().tolist())))

    def pop_stats(self) -> list[dict[str, float]]:
        """Per seed: mean diagnostics since the last call, then reset (checks finiteness)."""
        self.check_finite()
        n = max(self._stats.count, 1)
        out = []
        for row in self._stats.sums().tolist():
            m = {k: v / n for k, v in zip(_STAT_NAMES, row)}
            m["gradient_steps"] = float(self.gradient_steps_done)
            out.append(m)
        self._stats.reset()
        return out

    # -- checkpoint -------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "seeds": list(self.seeds), "params": self.params.flat.clone(),
            "target": self.target.flat.clone(), "optimizer": self.optimizer.state_dict(),
            "generators": [g.get_state() for g in self.generators],
            "buffer": self.buffer.state_dict(), "gradient_steps_done": self.gradient_steps_done,
        }

    def load_state_dict(self, sd: dict[str, Any]) -> None:
        if list(sd["seeds"]) != self.seeds:
            raise ValueError(f"checkpoint holds seeds {list(sd['seeds'])}, not {self.seeds}")
        self.params.flat.copy_(sd["params"])
        self.target.flat.copy_(sd["target"])
        self.optimizer.load_state_dict(sd["optimizer"])
        for g, state in zip(self.generators, sd["generators"]):
            g.set_state(state)
        self.buffer.load_state_dict(sd["buffer"])
        self.gradient_steps_done = int(sd["gradient_steps_done"])
