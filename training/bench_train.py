"""Training speed: our DDPG trainer vs Stable-Baselines3's DDPG, same MDP and config.

    python -m training.bench_train [--config training/configs/ddpg_paper.yaml]
        [--steps 30000] [--json] [--sb3-stock]

Both train for ``--steps`` environment transitions from scratch on the same MDP
(training/env.py; ours batched over ``num_envs`` ships, SB3 on the gymnasium form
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
machine) and ``load_average`` (``os.getloadavg()`` before and after the section).
Needs the benchmark-only extra ``stable-baselines3==2.9.2`` (requirements/bench.lock).
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.bench_train", file=sys.stderr)
    sys.exit(2)

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from training.config import ConfigError, load_config
from training.env import ShipWaypointEnv
from training.train import REPO_ROOT, Trainer


def bench_ours(cfg, steps: int, seeds: Optional[list[int]] = None) -> tuple[float, float]:
    """Env steps per second and per seed of our trainer: the training loop (act, step, store,
    update, log rows every log interval), no validation, no checkpoints, no final plot.
    Returns (per wall second, per CPU second of this process)."""
    cfg.total_steps = steps
    cfg.validation.start_after_steps = 10 * steps + 1
    cfg.checkpoint_interval_steps = 0
    with tempfile.TemporaryDirectory() as d:
        tr = Trainer(cfg, Path(d), progress=False, seeds=seeds)
        t0, c0 = time.perf_counter(), time.process_time()
        last_log = 0
        while tr.env_steps < steps:
            tr.collect()
            tr.learn()
            if tr.env_steps - last_log >= cfg.log_interval_steps:
                tr.log_rows(0.0, 1.0, 0, None)
                last_log = tr.env_steps
        return (tr.env_steps / (time.perf_counter() - t0),
                tr.env_steps / (time.process_time() - c0))


def _load() -> list[float]:
    """The 1, 5 and 15 minute load averages of the machine (``os.getloadavg``)."""
    return [round(x, 2) for x in os.getloadavg()]


def bench_ensemble(config: str, steps: int, k: int, repeats: int) -> dict:
    """The ``ensemble`` section: k seeds at once against one seed alone, ``repeats`` pairs of
    blocks of ``steps`` transitions per seed (the order within a pair alternating), after an
    untimed warm-up of each kind; median and range of the per-pair ratios (module docstring)."""
    seeds = list(range(k))
    warm = min(steps, 4_000)
    bench_ours(load_config(config), warm)              # compiled kernels, allocator, caches
    bench_ours(load_config(config), warm, seeds=seeds)
    load_before = _load()
    single, ens = [], []
    for r in range(repeats):
        for kind in ((1, k) if r % 2 == 0 else (k, 1)):
            res = bench_ours(load_config(config), steps, seeds=None if kind == 1 else seeds)
            (single if kind == 1 else ens).append(res)
    ratios = [k * e[0] / s[0] for s, e in zip(single, ens)]
    cpu_ratios = [k * e[1] / s[1] for s, e in zip(single, ens)]
    per_seed = statistics.median(e[0] for e in ens)
    return {"k": k, "steps_per_s_per_seed": round(per_seed, 1),
            "total_steps_per_s": round(k * per_seed, 1),
            "single_steps_per_s": round(statistics.median(s[0] for s in single), 1),
            "ratio_vs_single": round(statistics.median(ratios), 2),
            "ratio_min": round(min(ratios), 2), "ratio_max": round(max(ratios), 2),
            "ratio_vs_single_cpu": round(statistics.median(cpu_ratios), 2),
            "repeats": repeats, "steps_per_block": steps,
            "load_average": {"before": load_before, "after": _load()}}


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


def main(argv: Optional[list[str]] = None) -> int:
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
    args = ap.parse_args(argv)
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
    load_start = _load()
    ours, ours_cpu = bench_ours(load_config(args.config), args.steps)
    d = cfg.ddpg
    sb3 = bench_sb3(cfg, args.steps, d.train_every_transitions, d.gradient_steps)
    out = {"ours_steps_per_s": round(ours, 1), "sb3_steps_per_s": round(sb3, 1),
           "ratio": round(ours / sb3, 2), "full_run_estimate_s": round(full / ours, 1),
           "full_run_estimate_cpu_s": round(full / ours_cpu, 1),
           "steps": args.steps, "num_envs": cfg.num_envs,
           "update": f"1 gradient step per {d.train_every_transitions} transitions (both)",
           "config": str(args.config), "load_average_start": load_start}
    if args.ensemble_k > 0:
        out["ensemble"] = bench_ensemble(args.config, args.steps, args.ensemble_k,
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
