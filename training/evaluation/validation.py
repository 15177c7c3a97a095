"""Validation cases for checkpoint selection and tuning: seeded random paths, MDP success rate.

Random multi-waypoint paths (never the paper's ellipse or eight): start at the origin heading
north at u' = 1; the first segment runs within +-30 deg of north; each following segment
turns by a uniform random angle in [-max_turn, max_turn] from the previous one; segment
lengths uniform in [segment_min_L, segment_max_L].
"""

from __future__ import annotations

import math
from typing import Any, Callable, Optional, Sequence

import numpy as np
import torch

from training.envs.paper_mdp import BatchedShipEnv, EnvConfig, random_turning_path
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


def run_paths(make_controller: Callable[[], Any], scenarios: Sequence[Scenario],
              per_path: Optional[Callable[[Scenario, Any], dict[str, Any]]] = None
              ) -> dict[str, Any]:
    """Run a fresh controller on each scenario; mean metrics and per-path rows.

    ``per_path(scenario, episode)``: more fields for a path's row, from its episode
    (``kcs_guidance.runner.EpisodeResult``), such as the benchmark's v2 completion."""
    rows = []
    for sc in scenarios:
        res = run_closed_loop(sc, make_controller())
        m = dict(res.metrics)
        if per_path is not None:
            m.update(per_path(sc, res))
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


SELECTION_RULES: tuple[str, ...] = ("paths_then_rms", "error_and_effort", "priced_error")


def check_selection(rule: str, rudder_weight_L_per_deg: float) -> None:
    """Raise ValueError naming the field for an unknown rule or a negative weight."""
    if rule not in SELECTION_RULES:
        raise ValueError(f"selection_rule: unknown {rule!r}; known: {list(SELECTION_RULES)}")
    if not (math.isfinite(rudder_weight_L_per_deg) and rudder_weight_L_per_deg >= 0):
        raise ValueError(f"selection_rudder_weight_L_per_deg must be finite and >= 0, got "
                         f"{rudder_weight_L_per_deg!r}")


def selection_key(res: dict[str, Any], rule: str = "paths_then_rms",
                  rudder_weight_L_per_deg: float = 0.0) -> tuple[float, float]:
    """Rank of a validation result (lower is better) under a selection rule.

    ``paths_then_rms`` (today's rule): (-paths completed, mean RMS cte [L]).
    ``error_and_effort``: (-paths completed, mean RMS cte [L] + w * mean |rudder| [deg]) with
    w = ``rudder_weight_L_per_deg`` [L/deg]: rudder effort priced in path error.
    ``priced_error``: (0, that same sum): no completion count, for validation paths with
    corners so sharp (150 deg) that no feasible turn passes each waypoint within 0.5 L, where
    the count is noise that would outrank the error.
    ``res``: a ``run_paths``-style dict (n_completed, rms_cte_L, mean_abs_rudder_deg).
    """
    check_selection(rule, rudder_weight_L_per_deg)
    cost = float(res["rms_cte_L"])
    if rule in ("error_and_effort", "priced_error"):
        cost += rudder_weight_L_per_deg * float(res["mean_abs_rudder_deg"])
    return (0.0 if rule == "priced_error" else -float(res["n_completed"]), cost)


def is_better_snapshot(res: dict[str, Any], best: Optional[dict[str, Any]], vcfg) -> bool:
    """Whether ``res`` replaces ``best`` as the selected snapshot under the rule of the
    :class:`training.config.ValidationConfig` ``vcfg``: it qualifies (single-waypoint success
    rate >= ``min_success``) and ranks lower by :func:`selection_key` (ties keep the old)."""
    if res["success_rate"] < vcfg.min_success:
        return False
    if best is None:
        return True
    rule, w = vcfg.selection_rule, vcfg.selection_rudder_weight_L_per_deg
    return selection_key(res, rule, w) < selection_key(best, rule, w)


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
