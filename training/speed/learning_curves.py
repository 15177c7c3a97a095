"""Learning curves of our TD3 / SAC against Stable-Baselines3's on the same MDP.

    python -m training.speed.learning_curves [--algorithms td3 sac] [--steps 60000] [--seeds 0 1]
        [--checkpoints 4] [--json]

For each algorithm, ours (training/learners/twin_critic.py; the seeds trained at once on stacked
networks, ``num_envs`` ships each) and SB3 2.9.2 (``TD3`` / ``SAC`` on the gymnasium form
``ShipWaypointEnv``, one ship, as bench_train.py builds SB3's DDPG) train ``--steps``
environment transitions from scratch on the MDP of ``training/configs/<alg>_paper.yaml``
with the same hyper-parameters: lr, 64x64 tanh actor and critics, gamma, batch, tau, replay
size, learning_starts, one gradient step per ``train_every_transitions`` transitions; TD3:
policy_delay, target noise and clip, Gaussian exploration noise; SAC: automatic temperature
from 1.0 toward -dim(action). Ours runs without ``actor_preact_penalty`` here (SB3 has none),
so both are the plain algorithm.

Printed per algorithm, implementation and seed: the mean return of the last 100 episodes
ended before each of ``--checkpoints`` evenly spaced step counts (the same measure for both:
episodes end at the same MDP's goal, miss or 160-step limit), and at the end the
deterministic policy's success rate on 100 seeded single-waypoint episodes
(``training.evaluation.validation.mdp_success_rate``, the same episodes for every policy), and the
wall time of the run (SB3's: one ship per step; ours: 16 ships batched, 2 seeds at once).
Needs ``stable-baselines3==2.9.2`` (requirements/bench.lock).
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.speed.learning_curves",
          file=sys.stderr)
    sys.exit(2)

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch

from training.config import TrainConfig, load_config
from training.envs.paper_mdp import ShipWaypointEnv
from training.learners.stacked import numerics
from training.train import REPO_ROOT, Trainer
from training.evaluation.validation import mdp_success_rate

EVAL_SEED = 777


def _curve(ends: np.ndarray, returns: np.ndarray, checkpoints: list[int]) -> list[float]:
    """Mean return of the last 100 episodes ended at or before each checkpoint (NaN: none)."""
    out = []
    for c in checkpoints:
        r = returns[ends <= c][-100:]
        out.append(round(float(r.mean()), 2) if len(r) else float("nan"))
    return out


def run_ours(cfg: TrainConfig, seeds: list[int], checkpoints: list[int]) -> list[dict]:
    """Our learner, the seeds at once; per seed the curve, final success and the wall time."""
    cfg.ddpg.actor_preact_penalty = 0.0
    cfg.validation.start_after_steps = 10 ** 12
    cfg.checkpoint_interval_steps = 0
    with tempfile.TemporaryDirectory() as d:
        tr = Trainer(cfg, Path(d), progress=False, seeds=seeds)
        ends = [[] for _ in seeds]
        rets = [[] for _ in seeds]
        t0 = time.perf_counter()
        while tr.env_steps < cfg.total_steps:
            _collect_with_returns(tr, ends, rets)
            tr.learn()
        wall = time.perf_counter() - t0
        out = []
        for k, s in enumerate(seeds):
            sr = mdp_success_rate(tr.learner.actor_module(k).eval(), cfg.env, 100, EVAL_SEED)
            out.append({"seed": s, "curve": _curve(np.array(ends[k]), np.array(rets[k]),
                                                   checkpoints),
                        "success_rate": sr["success_rate"], "wall_s": round(wall, 1)})
        return out


def _collect_with_returns(tr: Trainer, ends: list, rets: list) -> None:
    """One batched step of the trainer, recording each ended episode's (step, return)."""
    env, lrn, n = tr.env, tr.learner, tr.cfg.num_envs
    obs_t = torch.from_numpy(env.obs)
    a, _ = lrn.act(obs_t, explore=True)
    next_obs, rew, term, trunc, info = env.step(a.numpy()[:, 0])
    lrn.buffer.add(obs_t, a, torch.from_numpy(rew), torch.from_numpy(next_obs),
                   torch.from_numpy(term))
    tr.env_steps += n
    for i in np.flatnonzero(term | trunc):
        ends[i // n].append(tr.env_steps)
        rets[i // n].append(float(info["episode_return"][i]))


class _SB3Actor:
    """An SB3 model's deterministic policy as a callable obs (B, n) -> action (B, 1)."""

    def __init__(self, model):
        self.model = model

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        act, _ = self.model.predict(obs.numpy(), deterministic=True)
        return torch.as_tensor(np.asarray(act, dtype=np.float32)).reshape(-1, 1)


def sb3_model(alg: str, cfg: TrainConfig, env, seed: int):
    """SB3's TD3 or SAC with the config's hyper-parameters."""
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    d = cfg.ddpg
    common = dict(learning_rate=d.learning_rate, buffer_size=d.buffer_size,
                  learning_starts=d.learning_starts, batch_size=d.batch_size, tau=d.tau,
                  gamma=d.gamma, train_freq=(d.train_every_transitions, "step"),
                  gradient_steps=d.gradient_steps, seed=seed, device="cpu", verbose=0,
                  policy_kwargs={"net_arch": {"pi": list(d.actor_hidden),
                                              "qf": list(d.critic_hidden)},
                                 "activation_fn": {"tanh": torch.nn.Tanh,
                                                   "relu": torch.nn.ReLU}[d.activation]})
    if alg == "td3":
        return TD3("MlpPolicy", env, policy_delay=cfg.td3.policy_delay,
                   target_policy_noise=cfg.td3.target_noise,
                   target_noise_clip=cfg.td3.target_noise_clip,
                   action_noise=NormalActionNoise(np.zeros(1), np.full(1, d.noise_sigma_action)),
                   **common)
    return SAC("MlpPolicy", env, ent_coef=f"auto_{cfg.sac.init_alpha}",
               target_entropy=cfg.sac.entropy_target, **common)


def run_sb3(alg: str, cfg: TrainConfig, seed: int, checkpoints: list[int]) -> dict:
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(ShipWaypointEnv(cfg.env))
    model = sb3_model(alg, cfg, env, seed)
    t0 = time.perf_counter()
    model.learn(total_timesteps=cfg.total_steps)
    wall = time.perf_counter() - t0
    ends = np.cumsum(env.get_episode_lengths())
    curve = _curve(ends, np.array(env.get_episode_rewards()), checkpoints)
    sr = mdp_success_rate(_SB3Actor(model), cfg.env, 100, EVAL_SEED)
    return {"seed": seed, "curve": curve, "success_rate": sr["success_rate"],
            "wall_s": round(wall, 1)}


def compare(alg: str, steps: int, seeds: list[int], n_checkpoints: int) -> dict[str, Any]:
    """Ours and SB3's figures for one algorithm."""
    path = REPO_ROOT / f"training/configs/{alg}_paper.yaml"
    checkpoints = [int(steps * (i + 1) / n_checkpoints) for i in range(n_checkpoints)]
    cfg = load_config(path)
    cfg.total_steps = steps
    ours = run_ours(cfg, seeds, checkpoints)
    sb3 = []
    for s in seeds:
        c = load_config(path)
        c.total_steps = steps
        sb3.append(run_sb3(alg, c, s, checkpoints))
    return {"algorithm": alg, "config": str(path.relative_to(REPO_ROOT)), "steps": steps,
            "checkpoints": checkpoints, "numerics": numerics(),
            "ours": ours, "sb3": sb3}


def _print(res: dict[str, Any]) -> None:
    print(f"\n{res['algorithm']} ({res['config']}, {res['steps']} steps): mean return of the "
          f"last 100 episodes at steps {res['checkpoints']}; final deterministic success")
    print(f"  numerics: {res['numerics']}")
    for impl in ("ours", "sb3"):
        for r in res[impl]:
            print(f"  {impl:>4} seed {r['seed']}: {r['curve']}  success {r['success_rate']:.2f}"
                  f"  wall {r['wall_s']} s")


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algorithms", nargs="+", default=["td3", "sac"], choices=["td3", "sac"])
    ap.add_argument("--steps", type=int, default=60_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--checkpoints", type=int, default=4)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.steps < 1000 or args.checkpoints < 1:
        print("error: --steps must be >= 1000 and --checkpoints >= 1", file=sys.stderr)
        return 2
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("stable-baselines3 is not installed: pip install stable-baselines3==2.9.2 "
              "(requirements/bench.lock)", file=sys.stderr)
        return 1
    torch.set_num_threads(1)
    results = [compare(a, args.steps, args.seeds, args.checkpoints) for a in args.algorithms]
    if args.json:
        print(json.dumps(results))
    else:
        for r in results:
            _print(r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
