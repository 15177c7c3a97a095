"""Training speed: our DDPG trainer vs Stable-Baselines3's DDPG, same MDP and config.

    python -m training.speed.trainer [--config training/configs/ddpg_paper.yaml]
        [--steps 30000] [--json] [--sb3-stock]

Both train for ``--steps`` environment transitions from scratch on the same MDP
(training/envs/paper_mdp.py; ours batched over ``num_envs`` ships, SB3 on the gymnasium form
``ShipWaypointEnv``, one ship, as SB3's DDPG is normally run) with the same hyper-parameters:
lr, 64x64 tanh actor and critic, gamma, batch 32, Gaussian noise, tau, replay size,
learning_starts, and "update frequency 10" read the same way: one gradient step per 10
transitions (SB3: ``train_freq=10, gradient_steps=1``). One torch thread for both.
``--sb3-stock`` also times SB3 with its default ``train_freq=1, gradient_steps=1`` (one
gradient step per transition), reported as ``sb3_stock_steps_per_s``.

Prints ``{"ours_steps_per_s", "sb3_steps_per_s", "ratio", "full_run_estimate_s", ...}``;
``full_run_estimate_s`` = total_steps of the config / ours_steps_per_s (the training loop
only; the validation passes and the final plot of a real run add a little);
``full_run_estimate_cpu_s`` the same from this process's CPU time (one thread: the wall time
on an otherwise idle core; on a shared machine the wall figure also holds the waits).
``phases``: where that run's time went, scaled to the config's full run
(``collect_full_run_s``: acting, stepping the ships and storing, alone, which no faster
learner can bring ``full_run_estimate_s`` below; ``learn_full_run_s``: the gradient steps;
``learn_share``; ``collect_ms_per_batched_step`` and ``gradient_step_ms``, one call of each
inside the loop).
``ensemble``: ``--ensemble-k`` seeds (default 8) trained at once on stacked networks for
``--steps`` transitions each, against one seed alone over the same ``--steps``;
``ratio_vs_single`` = k x (per-seed env steps/s of the ensemble) / (env steps/s of one seed
alone): seeds trained per unit of time (target >= 4 for k = 8, i.e. k seeds in one process
cost at most k / 4 times one seed). Both are measured in this run, after an untimed warm-up of
each, in ``--ensemble-repeats`` pairs of blocks (one lone-seed block, one ensemble block, their
order alternating so that a drift of the machine's load hits both alike); each pair gives a
ratio, and the section reports the median ratio with the lowest and highest
(``ratio_min``/``ratio_max``), the medians of both throughputs, the same ratio from CPU time
(``ratio_vs_single_cpu``: this process's CPU seconds, which leave out the waits of a shared
machine), the same median ratio for each phase (``collect_ratio``, ``learn_ratio``: which of
the two the ensemble is bound by), ``load_average`` (``os.getloadavg()`` before and after
the section) and ``pairs``: each pair's two throughputs and ratio, in time order, with the
seconds from the section's start to the pair's end (``end_s``).
``numerics``: torch's version and the CPU capability its kernels dispatch to.
Needs the benchmark-only extra ``stable-baselines3==2.9.2`` (requirements/bench.lock).
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.speed.trainer", file=sys.stderr)
    sys.exit(2)

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import torch

from kcs_common.results import command_line, publish
from training.config import ConfigError, TrainConfig, load_config
from training.envs.paper_mdp import ShipWaypointEnv
from training.learners.stacked import numerics
from training.train import REPO_ROOT, Trainer


@dataclass
class LoopTiming:
    """One timed block of the training loop (:func:`bench_ours`): throughput and where the
    wall time went. ``env_steps`` counts transitions per seed (as ``Trainer.env_steps``)."""

    env_steps: int
    wall_s: float
    cpu_s: float
    collect_s: float         # acting (actor forward + noise), the batched ship step, storing
    learn_s: float           # the gradient steps owed (``Trainer.learn``)
    gradient_steps: int

    @property
    def steps_per_s(self) -> float:
        return self.env_steps / self.wall_s

    @property
    def steps_per_cpu_s(self) -> float:
        return self.env_steps / self.cpu_s


def bench_ours(cfg, steps: int, seeds: Optional[list[int]] = None) -> LoopTiming:
    """Time our trainer's loop for ``steps`` transitions per seed: act, step, store, update, a
    log row every log interval; no validation, no checkpoints, no final plot."""
    cfg.total_steps = steps
    cfg.validation.start_after_steps = 10 * steps + 1
    cfg.checkpoint_interval_steps = 0
    with tempfile.TemporaryDirectory() as d:
        tr = Trainer(cfg, Path(d), progress=False, seeds=seeds)
        collect_s = learn_s = 0.0
        t0, c0 = time.perf_counter(), time.process_time()
        last_log = 0
        while tr.env_steps < steps:
            t_a = time.perf_counter()
            tr.collect()
            t_b = time.perf_counter()
            tr.learn()
            t_c = time.perf_counter()
            collect_s += t_b - t_a
            learn_s += t_c - t_b
            if tr.env_steps - last_log >= cfg.log_interval_steps:
                tr.log_rows(0.0, 1.0, 0, None)
                last_log = tr.env_steps
        return LoopTiming(tr.env_steps, time.perf_counter() - t0, time.process_time() - c0,
                          collect_s, learn_s, tr.learner.gradient_steps_done)


def phases(t: LoopTiming, full_steps: int, num_envs: int) -> dict:
    """Where one block's loop time went, scaled to a run of ``full_steps`` transitions per
    seed: ``collect_full_run_s`` is what acting, stepping the ``num_envs`` ships and storing
    alone would take (a floor under ``full_run_estimate_s`` that no faster learner can go
    below), ``learn_full_run_s`` the gradient steps; ``collect_ms_per_batched_step`` and
    ``gradient_step_ms`` are one call of each inside the loop."""
    scale = full_steps / t.env_steps
    return {"collect_full_run_s": round(t.collect_s * scale, 1),
            "learn_full_run_s": round(t.learn_s * scale, 1),
            "learn_share": round(t.learn_s / (t.collect_s + t.learn_s), 3),
            "collect_ms_per_batched_step": round(1e3 * t.collect_s * num_envs / t.env_steps, 3),
            "gradient_step_ms": round(1e3 * t.learn_s / max(t.gradient_steps, 1), 3)}


def _load() -> list[float]:
    """The 1, 5 and 15 minute load averages of the machine (``os.getloadavg``)."""
    return [round(x, 2) for x in os.getloadavg()]


def bench_ensemble(make_cfg: Callable[[], TrainConfig], steps: int, k: int, repeats: int
                   ) -> dict:
    """The ``ensemble`` section: k seeds at once against one seed alone, ``repeats`` pairs of
    blocks of ``steps`` transitions per seed (the order within a pair alternating), after an
    untimed warm-up of each kind; median and range of the per-pair ratios (module docstring).
    ``make_cfg`` gives a fresh config for each block (``bench_ours`` edits the one it gets)."""
    seeds = list(range(k))
    warm = min(steps, 4_000)
    bench_ours(make_cfg(), warm)                 # compiled kernels, allocator, caches
    bench_ours(make_cfg(), warm, seeds=seeds)
    load_before = _load()
    t0 = time.perf_counter()
    single, ens, ends = [], [], []
    for r in range(repeats):
        for kind in ((1, k) if r % 2 == 0 else (k, 1)):
            res = bench_ours(make_cfg(), steps, seeds=None if kind == 1 else seeds)
            (single if kind == 1 else ens).append(res)
        ends.append(time.perf_counter() - t0)
    pairs = list(zip(single, ens))
    ratios = [k * e.steps_per_s / s.steps_per_s for s, e in pairs]
    cpu_ratios = [k * e.steps_per_cpu_s / s.steps_per_cpu_s for s, e in pairs]
    per_seed = statistics.median(e.steps_per_s for e in ens)
    return {"k": k, "steps_per_s_per_seed": round(per_seed, 1),
            "total_steps_per_s": round(k * per_seed, 1),
            "single_steps_per_s": round(statistics.median(s.steps_per_s for s in single), 1),
            "ratio_vs_single": round(statistics.median(ratios), 2),
            "ratio_min": round(min(ratios), 2), "ratio_max": round(max(ratios), 2),
            "ratio_vs_single_cpu": round(statistics.median(cpu_ratios), 2),
            # the same ratio for each phase of the loop (equal transitions per seed)
            "collect_ratio": round(statistics.median(
                k * s.collect_s / e.collect_s for s, e in pairs), 2),
            "learn_ratio": round(statistics.median(
                k * s.learn_s / e.learn_s for s, e in pairs), 2),
            "repeats": repeats, "steps_per_block": steps,
            "load_average": {"before": load_before, "after": _load()},
            # every pair in time order: on a shared virtual machine the host's state moves
            # both throughputs, and not alike (docs/training.md, "Speed, and how it is measured")
            "pairs": [{"end_s": round(t, 1), "single_steps_per_s": round(s.steps_per_s),
                       "steps_per_s_per_seed": round(e.steps_per_s), "ratio": round(q, 2)}
                      for t, (s, e), q in zip(ends, pairs, ratios)]}


def bench_sb3(cfg, steps: int, train_freq: int, gradient_steps: int) -> float:
    """Env steps per second of SB3 DDPG on ShipWaypointEnv with the same hyper-parameters."""
    from stable_baselines3 import DDPG
    from stable_baselines3.common.noise import NormalActionNoise

    d = cfg.ddpg
    act = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[d.activation]
    env = ShipWaypointEnv(cfg.env)
    model = DDPG(
        "MlpPolicy", env, learning_rate=d.learning_rate, buffer_size=d.buffer_size,
        learning_starts=d.learning_starts, batch_size=d.batch_size, tau=d.tau, gamma=d.gamma,
        train_freq=(train_freq, "step"), gradient_steps=gradient_steps,
        action_noise=NormalActionNoise(np.zeros(1), np.full(1, d.noise_sigma_action)),
        policy_kwargs={"net_arch": {"pi": list(d.actor_hidden), "qf": list(d.critic_hidden)},
                       "activation_fn": act},
        seed=cfg.seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    return steps / (time.perf_counter() - t0)


def _parse_args(argv: Optional[list[str]]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(REPO_ROOT / "training/configs/ddpg_paper.yaml"))
    ap.add_argument("--steps", type=int, default=30_000)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--ensemble-k", type=int, default=8,
                    help="seeds of the ensemble timing (0: skip it)")
    ap.add_argument("--ensemble-repeats", type=int, default=5,
                    help="pairs of (one seed, ensemble) timing blocks; the median ratio is "
                         "reported")
    ap.add_argument("--sb3-stock", action="store_true",
                    help="also time SB3 with train_freq=1, gradient_steps=1")
    return ap.parse_args(argv)


def main(argv: Optional[list[str]] = None) -> int:
    args = _parse_args(argv)
    if args.steps < 1 or args.ensemble_k < 0 or args.ensemble_repeats < 1:
        print("bench_train: need --steps >= 1, --ensemble-k >= 0 and --ensemble-repeats >= 1",
              file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(exc, file=sys.stderr)
        return 2
    full = cfg.total_steps
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("stable-baselines3 is not installed: pip install stable-baselines3==2.9.2 "
              "(requirements/bench.lock)", file=sys.stderr)
        return 1
    def ours_cfg() -> TrainConfig:
        return load_config(args.config)

    load_start = _load()
    timing = bench_ours(ours_cfg(), args.steps)
    ours, ours_cpu = timing.steps_per_s, timing.steps_per_cpu_s
    d = cfg.ddpg
    sb3 = bench_sb3(cfg, args.steps, d.train_every_transitions, d.gradient_steps)
    out = {"ours_steps_per_s": round(ours, 1), "sb3_steps_per_s": round(sb3, 1),
           "ratio": round(ours / sb3, 2), "full_run_estimate_s": round(full / ours, 1),
           "full_run_estimate_cpu_s": round(full / ours_cpu, 1),
           "phases": phases(timing, full, cfg.num_envs),
           "steps": args.steps, "num_envs": cfg.num_envs,
           "update": f"1 gradient step per {d.train_every_transitions} transitions (both)",
           "config": str(args.config), "numerics": numerics(),
           "load_average_start": load_start}
    if args.ensemble_k > 0:
        out["ensemble"] = bench_ensemble(ours_cfg, args.steps, args.ensemble_k,
                                         args.ensemble_repeats)
    if args.sb3_stock:
        stock = bench_sb3(cfg, args.steps, 1, 1)
        out["sb3_stock_steps_per_s"] = round(stock, 1)
        out["ratio_vs_stock"] = round(ours / stock, 2)
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:>24}: {v}")
    publish("trainer_bench", out, command_line("training.speed.trainer", argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
