"""Validation cases for checkpoint selection and tuning: seeded random paths, MDP success rate.

Random multi-waypoint paths (never the paper's ellipse or eight): start at the origin heading
north at u' = 1; the first segment runs within +-30 deg of north; each following segment
turns by a uniform random angle in [-max_turn, max_turn] from the previous one; segment
lengths uniform in [segment_min_L, segment_max_L].
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np
import torch

from training.env import BatchedShipEnv, EnvConfig, random_turning_path
from kcs_guidance.paths import Scenario
from kcs_guidance.runner import run_closed_loop


def random_paths(seed: int, n_paths: int, n_waypoints: int, segment_min_L: float,
                 segment_max_L: float, max_turn_deg: float, prefix: str = "val"
                 ) -> list[Scenario]:
    """``n_paths`` calm scenarios of ``n_waypoints`` random waypoints each (see module doc)."""
    rng = np.random.default_rng(seed)
    out = []
    for j in range(n_paths):
        heading = math.radians(rng.uniform(-30.0, 30.0))
        wps = random_turning_path(rng, np.zeros(2), heading, n_waypoints, segment_min_L,
                                  segment_max_L, max_turn_deg, turn_first=False)
        out.append(Scenario(name=f"{prefix}_{j}", waypoints_L=wps,
                            description=f"random validation path {j} (seed {seed})"))
    return out


def validation_paths(vcfg) -> list[Scenario]:
    """The validation paths of a :class:`config.ValidationConfig`."""
    return random_paths(vcfg.seed, vcfg.n_paths, vcfg.n_waypoints, vcfg.segment_min_L,
                        vcfg.segment_max_L, vcfg.max_turn_deg)


def run_paths(make_controller: Callable[[], Any], scenarios: Sequence[Scenario]
              ) -> dict[str, Any]:
    """Run a fresh controller on each scenario; mean metrics and per-path rows."""
    rows = []
    for sc in scenarios:
        res = run_closed_loop(sc, make_controller())
        m = dict(res.metrics)
        m["scenario"] = sc.name
        m["termination"] = res.termination
        rows.append(m)
    completed = all(r.get("completed", False) for r in rows)
    return {
        "all_completed": bool(completed),
        "n_completed": int(sum(bool(r.get("completed", False)) for r in rows)),
        "rms_cte_L": float(np.mean([r["rms_cte_L"] for r in rows])),
        "max_cte_L": float(np.max([r["max_cte_L"] for r in rows])),
        "mean_abs_rudder_deg": float(np.mean([r["mean_abs_rudder_deg"] for r in rows])),
        "rudder_rate_rms_deg_s": float(np.mean([r["rudder_rate_rms_deg_s"] for r in rows])),
        "paths": rows,
    }


@torch.no_grad()
def mdp_success_rate(actor: torch.nn.Module, env_cfg: EnvConfig, n_episodes: int, seed: int
                     ) -> dict[str, float]:
    """Deterministic actor on ``n_episodes`` random single-waypoint episodes of the MDP.

    All episodes run side by side (one BatchedShipEnv, no autoreset); each counts once, at
    its first end. Returns success rate, missed rate and mean return.
    """
    env = BatchedShipEnv(env_cfg, n_episodes, seed=seed, autoreset=False)
    obs = env.reset()
    done = np.zeros(n_episodes, dtype=bool)
    success = np.zeros(n_episodes, dtype=bool)
    missed = np.zeros(n_episodes, dtype=bool)
    ret = np.zeros(n_episodes)
    for _ in range(env_cfg.max_steps):
        a = actor(torch.from_numpy(obs)).numpy()[:, 0]
        obs, rew, term, trunc, info = env.step(a)
        live = ~done
        ret[live] += rew[live]
        success |= live & info["success"]
        missed |= live & info["missed"]
        done |= term | trunc
        if done.all():
            break
    return {"success_rate": float(success.mean()), "missed_rate": float(missed.mean()),
            "mean_return": float(ret.mean()), "episodes": int(n_episodes)}
