"""Train the path-following agent (paper section 4) in-process, no ROS graph: DDPG (the
paper's), or TD3 / SAC with the config's ``algorithm: td3 | sac`` (training/learners/twin_critic.py).

    python -m training.train --config training/configs/ddpg_paper.yaml [--seed 1]
        [--run-dir training/runs/<name>_s<seed>] [--resume] [--total-steps N] [--no-progress]

Writes into the run folder (by default under training/runs/, which git ignores: a policy is
shipped with ``python -m training.ship_policy``):

- always: ``config.yaml`` (the resolved config), ``log.csv`` (one row per
  ``log_interval_steps``), ``train.log`` (events: start, validation, lock warnings, stop
  reasons, end), ``returns_loss.png`` (the paper's Fig. 2: episode returns and losses),
  ``policy_final.*`` (actor weights, safetensors + JSON; not after a NaN stop) and
  ``summary.json``;
- from the first validation on (``validation.start_after_steps``): ``policy_best.*``, the
  selected snapshot (and ``snapshots/`` with ``validation.keep_snapshots``);
- with ``checkpoint_interval_steps`` > 0: ``checkpoint.pt`` (latest full state for
  ``--resume``; large).

Seeded: the same config and seed give the same weights (single torch thread, every random
draw from seeded generators). A NaN/inf loss stops the run with a message (exit code 2).
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.train", file=sys.stderr)
    sys.exit(2)

import argparse
import csv
import dataclasses
import io
import itertools
import json
import math
import subprocess
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np
import torch
import yaml

from training.config import ConfigError, TrainConfig, load_config
from training.learners.twin_critic import make_learner
from training.learners.ddpg import NonFiniteLossError
from training.learners.stacked import numerics, stack_mismatches
from training.learners.warm_start import InitActorError, start_actor_from
from training.envs.paper_mdp import BatchedShipEnv
from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.policy import save_policy
from training.evaluation.validation import is_better_snapshot, mdp_success_rate, run_paths, validation_paths

REPO_ROOT = Path(__file__).resolve().parents[1]
CSV_FIELDS = ("env_steps", "episodes", "return_mean100", "success_rate100", "missed_rate100",
              "ep_len_mean100", "critic_loss", "actor_loss", "q_mean", "actor_preact_abs",
              "actor_saturated_frac", "gradient_steps", "val_success", "val_all_completed",
              "val_rms_cte_L", "val_mean_abs_rudder_deg", "lock_suspected", "steps_per_s",
              "wall_s")


def repo_path(path: str | Path) -> Path:
    """A config's file path: as given when absolute, else from the repository root."""
    p = Path(path)
    return p if p.is_absolute() else REPO_ROOT / p


def git_commit() -> str:
    """``git rev-parse HEAD`` of the repository (read-only), or 'unknown'."""
    try:
        out = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def git_dirty() -> Optional[bool]:
    """True when the working tree has uncommitted changes (``git status --porcelain``)."""
    try:
        out = subprocess.run(["git", "-C", str(REPO_ROOT), "status", "--porcelain"],
                             capture_output=True, text=True, timeout=10)
        return bool(out.stdout.strip()) if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def _action_metadata(cfg: TrainConfig) -> dict[str, Any]:
    """The policy JSON's ``action`` entry: the env's residual ActionSpec (the controller
    rebuilds the PD-ILOS base from it), else the absolute entry (as shipped)."""
    if cfg.env.action_spec.residual:
        return cfg.env.action_spec.to_dict()
    return {"definition": ("delta_c_rad = tanh(actor(obs)) * action_scale_rad"
                           + (" (actor: the mean of SAC's Gaussian, the deterministic "
                              "action)" if cfg.algorithm == "sac" else "")),
            "limit_deg": math.degrees(cfg.ddpg.action_scale_rad)}


def policy_metadata(cfg: TrainConfig, extra: Optional[dict] = None) -> dict[str, Any]:
    """Metadata stored beside the actor weights (observation, controller, config, commit)."""
    meta = {
        "name": cfg.name,
        "algorithm": cfg.algorithm,
        "observation": cfg.env.observation_spec.to_dict(),
        "action": _action_metadata(cfg),
        "dt_nd": cfg.env.dt_nd,
        "controller": {"switch_radius_L": cfg.controller.switch_radius_L,
                       "final_radius_L": cfg.controller.final_radius_L},
        "config": cfg.to_dict(),
        # what the trained bits hang on beside the config (docs/training.md, "Reproducibility")
        "numerics": numerics(),
        "git_commit": git_commit(),
        "git_dirty": git_dirty(),
    }
    if extra:
        meta.update(extra)
    return meta


def use_one_core() -> None:
    """One torch thread and one numba thread: a trainer keeps to one core (seeded runs are
    deterministic; an ensemble's 128 ships would otherwise start numba's parallel pool, whose
    spinning threads slow torch's kernels on a busy machine; a sweep runs a trial per core)."""
    import numba
    torch.set_num_threads(1)
    numba.set_num_threads(1)


def validation_figures(actor: torch.nn.Module, cfg: TrainConfig,
                       paths: Optional[Sequence[Any]] = None) -> dict[str, Any]:
    """The deterministic ``actor`` on the MDP (success rate of ``validation.n_episodes``) and
    on the validation paths (``paths``, default those of ``cfg.validation``): the figures
    checkpoint selection ranks, and a shipped policy carries."""
    v = cfg.validation
    paths = validation_paths(v) if paths is None else paths
    actor.eval()
    sr = mdp_success_rate(actor, cfg.env, v.n_episodes, seed=v.seed + 1)
    spec, c = cfg.env.observation_spec, cfg.controller
    act = cfg.env.action_spec     # residual: the controller adds the PD-ILOS base
    res = run_paths(lambda: DDPGController(actor, spec, None, c.switch_radius_L,
                                           c.final_radius_L, action=act), paths)
    return {"success_rate": sr["success_rate"], "all_completed": res["all_completed"],
            "n_completed": res["n_completed"], "rms_cte_L": res["rms_cte_L"],
            "max_cte_L": res["max_cte_L"], "mean_abs_rudder_deg": res["mean_abs_rudder_deg"],
            "rudder_rate_rms_deg_s": res["rudder_rate_rms_deg_s"]}


class CsvLog:
    """``log.csv`` of one run: the header once, then one appended line per row."""

    def __init__(self, path: Path, rows: Sequence[dict[str, Any]] = ()):
        self.path = Path(path)
        with open(self.path, "w", newline="") as f:      # a fresh run, or the rows of a resume
            w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            w.writeheader()
            for r in rows:
                w.writerow({k: r.get(k, "") for k in CSV_FIELDS})

    def append(self, row: dict[str, Any]) -> None:
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=CSV_FIELDS).writerow(
                {k: row.get(k, "") for k in CSV_FIELDS})


class SeedRun:
    """Bookkeeping of one seed: its run folder, last 100 episodes, log rows, selection."""

    def __init__(self, cfg: TrainConfig, run_dir: Path, progress: bool):
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.progress = progress
        self.recent: deque = deque(maxlen=100)       # (return, success, missed, length)
        self.episodes = 0
        self.rows: list[dict[str, Any]] = []
        self.best: Optional[dict[str, Any]] = None
        self.lock_reported = False
        self.status = "running"
        self.csv: Optional[CsvLog] = None

    def log_event(self, env_steps: int, text: str) -> None:
        line = f"[{env_steps:>9d}] {text}"
        with open(self.run_dir / "train.log", "a") as f:
            f.write(line + "\n")
        if self.progress:
            from tqdm import tqdm
            tqdm.write(line)

    def record_episodes(self, info: dict[str, np.ndarray], ended: Sequence[int]) -> None:
        """Append the episodes that ended (ship indices of this seed's group)."""
        for i in ended:
            self.recent.append((float(info["episode_return"][i]), float(info["success"][i]),
                                float(info["missed"][i]), float(info["episode_length"][i])))
        self.episodes += len(ended)

    def state(self) -> dict[str, Any]:
        return {"recent": [list(r) for r in self.recent], "episodes": self.episodes,
                "best": json.dumps(self.best), "lock_reported": self.lock_reported,
                "rows": json.dumps(self.rows), "status": self.status}

    def load_state(self, sd: dict[str, Any]) -> None:
        self.recent = deque((tuple(r) for r in sd["recent"]), maxlen=100)
        self.episodes = int(sd["episodes"])
        self.best = json.loads(sd["best"])
        self.lock_reported = bool(sd["lock_reported"])
        self.rows = json.loads(sd["rows"])
        self.status = str(sd["status"])
        self.csv = CsvLog(self.run_dir / "log.csv", self.rows)

    def make_row(self, env_steps: int, stats: dict[str, float], wall_s: float,
                 steps_per_s: float, val: Optional[dict]) -> dict[str, Any]:
        """One log row: the last 100 episodes, the learner's stats, validation, lock flag."""
        rec = np.array(self.recent, dtype=float) if self.recent else np.full((1, 4), np.nan)
        row = {"env_steps": env_steps, "episodes": self.episodes,
               "return_mean100": float(rec[:, 0].mean()),
               "success_rate100": float(rec[:, 1].mean()),
               "missed_rate100": float(rec[:, 2].mean()),
               "ep_len_mean100": float(rec[:, 3].mean()),
               "steps_per_s": steps_per_s, "wall_s": wall_s}
        row.update({k: stats[k] for k in ("critic_loss", "actor_loss", "q_mean",
                                          "actor_preact_abs", "actor_saturated_frac",
                                          "gradient_steps")})
        if val is not None:
            row.update({"val_success": val["success_rate"],
                        "val_all_completed": int(val["all_completed"]),
                        "val_rms_cte_L": val["rms_cte_L"],
                        "val_mean_abs_rudder_deg": val["mean_abs_rudder_deg"]})
        row["lock_suspected"] = int(env_steps >= self.cfg.lock_check_after_steps
                                    and row["success_rate100"] == 0.0
                                    and row["actor_saturated_frac"]
                                    >= self.cfg.lock_saturation_frac)
        return row

    def add_row(self, env_steps: int, row: dict[str, Any]) -> None:
        """Keep and append the row; say once when a lock is suspected."""
        if row["lock_suspected"] and not self.lock_reported:
            self.log_event(env_steps, (
                f"LOCK suspected: success 0 % over the last 100 episodes and "
                f"{100 * row['actor_saturated_frac']:.0f} % of actor outputs saturated "
                f"(mean |pre-tanh| {row['actor_preact_abs']:.1f}): rudder pinned at +-35 deg, "
                "the ship circles. See docs/training.md (observation scaling, "
                "actor_preact_penalty)."))
            self.lock_reported = True
        self.rows.append(row)
        if self.csv is None:
            self.csv = CsvLog(self.run_dir / "log.csv")
        self.csv.append(row)

    def select(self, actor: torch.nn.Module, res: dict[str, Any], n_paths: int) -> bool:
        """Snapshot and selection rule of the validation ``res``; True if it is the new best."""
        v = self.cfg.validation
        better = is_better_snapshot(res, self.best, v)
        if v.keep_snapshots:
            save_policy(actor, self.run_dir / "snapshots" / f"step_{res['env_steps']:08d}",
                        policy_metadata(self.cfg, {"training": {"seed": self.cfg.seed,
                                                                "validation": res}}))
        if better:
            self.best = dict(res)
            save_policy(actor, self.run_dir / "policy_best",
                        policy_metadata(self.cfg, {"training": {"seed": self.cfg.seed,
                                                                "selected": res}}))
        self.log_event(res["env_steps"], (
            f"validation: success {res['success_rate']:.2f}, paths {res['n_completed']}/"
            f"{n_paths}, rms cte {res['rms_cte_L']:.3f} L, mean |rudder| "
            f"{res['mean_abs_rudder_deg']:.1f} deg{'  <- best' if better else ''}"))
        return better

    def finish(self, actor: torch.nn.Module, env_steps: int, gradient_steps: int,
               wall_s: float) -> dict[str, Any]:
        """policy_final (unless stopped on NaN), the Fig. 2 plot and summary.json."""
        cfg = self.cfg
        if self.status != "stopped_nan":
            save_policy(actor, self.run_dir / "policy_final",
                        policy_metadata(cfg, {"training": {"seed": cfg.seed,
                                                           "env_steps": env_steps}}))
        try:
            plot_training(self.run_dir / "log.csv", self.run_dir / "returns_loss.png",
                          title=f"{cfg.name} seed {cfg.seed}")
        except Exception as exc:  # plotting must never lose a run
            self.log_event(env_steps, f"plot failed: {exc}")
        self.log_event(env_steps, f"end: {self.status} after {wall_s:.1f} s")
        summary = {"status": self.status, "env_steps": env_steps, "episodes": self.episodes,
                   "wall_s": wall_s, "steps_per_s": (env_steps / wall_s if wall_s > 0 else 0.0),
                   "gradient_steps": gradient_steps, "best": self.best,
                   "last_row": self.rows[-1] if self.rows else None, "seed": cfg.seed}
        (self.run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        return summary


class Trainer:
    """Env, learner and per-seed bookkeeping; ``run()`` trains to total_steps.

    ``seeds`` (default ``[cfg.seed]``): K seeds trained at once on stacked networks, each with
    its own networks, optimiser state, replay buffer, noise and group of ``num_envs`` ships,
    and each writing its own run folder, the same as a lone run of that seed would:
    ``run_dir`` itself for one seed, ``run_dir/<name>_s<seed>`` for several (or ``run_dirs``).
    ``env_steps`` and ``total_steps`` count the transitions of each seed.
    """

    def __init__(self, cfg: TrainConfig, run_dir: Path, progress: bool = True,
                 seeds: Optional[Sequence[int]] = None,
                 run_dirs: Optional[Sequence[Path]] = None):
        use_one_core()
        self.cfg = cfg
        self.seeds = [cfg.seed] if seeds is None else [int(s) for s in seeds]
        if len(set(self.seeds)) != len(self.seeds) or not self.seeds:
            raise ValueError(f"seeds must be distinct and at least one, got {self.seeds}")
        self.run_dir = Path(run_dir)
        if run_dirs is None:
            run_dirs = [self.run_dir] if len(self.seeds) == 1 else \
                [self.run_dir / f"{cfg.name}_s{s}" for s in self.seeds]
        self.checkpoint_path = Path(run_dirs[0]) / "checkpoint.pt"
        self.progress = progress
        self.runs = [SeedRun(dataclasses.replace(cfg, seed=s), d, progress)
                     for s, d in zip(self.seeds, run_dirs)]
        self.env = BatchedShipEnv(cfg.env, cfg.num_envs, group_seeds=self.seeds)
        self.learner = make_learner(cfg.algorithm, cfg.env.observation_spec.size, cfg.ddpg,
                                    cfg.td3, cfg.sac, seeds=self.seeds)
        #: where the actor started (ddpg.init_actor: a cloned policy), or None
        self.init_actor = None if not cfg.ddpg.init_actor else start_actor_from(
            self.learner, repo_path(cfg.ddpg.init_actor), cfg.env.observation_spec,
            cfg.env.action_spec, self.seeds)
        self.env.reset()
        self.env_steps = 0
        if len(self.seeds) > 1:
            self._warn_if_the_stack_is_not_the_seeds_alone()
        self.pending_updates = 0.0
        self.last_log_step = 0
        self.last_val_step = 0
        self.wall_offset = 0.0
        self._val_paths = validation_paths(cfg.validation)

    @property
    def rows(self) -> list[dict[str, Any]]:
        """The first seed's log rows."""
        return self.runs[0].rows

    @property
    def best(self) -> Optional[dict[str, Any]]:
        return self.runs[0].best

    def log_event(self, text: str) -> None:
        for r in self.runs:
            r.log_event(self.env_steps, text)

    def _warn_if_the_stack_is_not_the_seeds_alone(self) -> None:
        """Say so (stderr and every seed's train.log) where torch's batched matmul gives this
        ensemble's networks other bits than each seed's alone (:func:`stack_mismatches`)."""
        k, b = len(self.seeds), self.cfg.ddpg.batch_size
        # the rows each network is run on: the actor on a group's ships (acting) and on a
        # batch; the critic on a batch (targets) and on two in one pass (DDPG's TD and actor
        # terms)
        uses = (("actor", self.learner.actor_net, (self.cfg.num_envs, b)),
                ("critic", self.learner.critic_net, (b, 2 * b)))
        found = {name: stack_mismatches(net, net.k // k, rows) for name, net, rows in uses}
        found = {name: r for name, r in found.items() if r}
        if found:
            where = ", ".join(f"{name} at {r} rows" for name, r in found.items())
            text = (f"warning: at these sizes torch's batched matmul computes a stack of {k} "
                    f"seeds' networks in other bits than one seed's ({where}): each seed of this "
                    "ensemble is a valid run, but not bit for bit that seed trained alone")
            print(text, file=sys.stderr)
            self.log_event(text)

    # -- validation ------------------------------------------------------------------------
    def validate(self, k: int = 0) -> dict[str, Any]:
        """Seed k's deterministic actor on the MDP and on the validation paths; selection."""
        actor = self.learner.actor_module(k)
        res = {"env_steps": self.env_steps,
               **validation_figures(actor, self.cfg, self._val_paths)}
        self.runs[k].select(actor, res, len(self._val_paths))
        return res

    # -- checkpoint -------------------------------------------------------------------------
    def save_checkpoint(self, wall_s: float) -> None:
        sd = {
            "learner": self.learner.state_dict(),
            "env": _to_torch(self.env.state_dict()),
            "env_steps": self.env_steps, "pending_updates": self.pending_updates,
            "last_log_step": self.last_log_step, "last_val_step": self.last_val_step,
            "runs": [r.state() for r in self.runs], "wall_s": wall_s,
            "config": json.dumps(self.cfg.to_dict()), "seeds": list(self.seeds),
        }
        tmp = self.checkpoint_path.with_suffix(".pt.tmp")
        torch.save(sd, tmp)
        tmp.replace(self.checkpoint_path)

    def load_checkpoint(self) -> None:
        path = self.checkpoint_path
        sd = torch.load(path, weights_only=True)
        _check_same_config(path, json.loads(sd["config"]), self.cfg.to_dict())
        if list(sd["seeds"]) != self.seeds:
            raise SystemExit(f"{path}: checkpoint holds seeds {list(sd['seeds'])}, not "
                             f"{self.seeds}; refusing to resume")
        self.learner.load_state_dict(sd["learner"])
        self.env.load_state_dict(_to_numpy(sd["env"]))
        self.env_steps = int(sd["env_steps"])
        self.pending_updates = float(sd["pending_updates"])
        self.last_log_step = int(sd["last_log_step"])
        self.last_val_step = int(sd["last_val_step"])
        for r, rs in zip(self.runs, sd["runs"]):
            r.load_state(rs)
        self.wall_offset = float(sd["wall_s"])
        self.log_event(f"resumed from {path}")

    # -- the steps of the main loop -------------------------------------------------------
    def collect(self) -> None:
        """One batched step of every ship: act with noise, step, store, count episodes."""
        env, lrn = self.env, self.learner
        obs_t = torch.from_numpy(env.obs)
        a, _pre = lrn.act(obs_t, explore=True)
        next_obs, rew, term, trunc, info = env.step(a.numpy()[:, 0])
        lrn.buffer.add(obs_t, a, torch.from_numpy(rew), torch.from_numpy(next_obs),
                       torch.from_numpy(term))
        self.env_steps += self.cfg.num_envs
        ended = np.flatnonzero(term | trunc)
        if len(ended):
            self._record_episodes(info, ended)

    def _record_episodes(self, info: dict[str, np.ndarray], ended: np.ndarray) -> None:
        """Hand each seed the episodes of its ships that ended (``ended``: ship indices,
        ascending). Only the seeds with an ended episode are visited: about one ship a step
        ends with 8 seeds, and a numpy mask per seed cost some 20 us a step."""
        n = self.cfg.num_envs
        for k, ships in itertools.groupby(ended.tolist(), key=lambda i: i // n):
            self.runs[k].record_episodes(info, list(ships))

    def learn(self) -> None:
        """The gradient steps owed: one per ``train_every_transitions`` transitions stored."""
        dc = self.cfg.ddpg
        if self.learner.buffer.size < dc.learning_starts:
            return
        self.pending_updates += self.cfg.num_envs / dc.train_every_transitions
        while self.pending_updates >= 1.0:
            for _ in range(dc.gradient_steps):
                self.learner.gradient_step()
            self.pending_updates -= 1.0

    def maybe_validate(self) -> Optional[list[dict[str, Any]]]:
        v = self.cfg.validation
        if (self.env_steps - self.last_val_step < v.interval_steps
                or self.env_steps < v.start_after_steps):
            return None
        self.last_val_step = self.env_steps
        return [self.validate(k) if r.status == "running" else None
                for k, r in enumerate(self.runs)]

    def log_rows(self, wall_s: float, dt_s: float, dsteps: int,
                 vals: Optional[list]) -> list[dict[str, Any]]:
        """A log row for every running seed; a seed with a lock and stop_on_lock stops."""
        stats = self.learner.pop_stats()
        rows = []
        for k, run in enumerate(self.runs):
            if run.status != "running":
                continue
            row = run.make_row(self.env_steps, stats[k], wall_s, dsteps / max(dt_s, 1e-9),
                               vals[k] if vals else None)
            run.add_row(self.env_steps, row)
            rows.append(row)
            if row["lock_suspected"] and self.cfg.stop_on_lock:
                run.status = "stopped_lock"
                run.finish(self.learner.actor_module(k), self.env_steps,
                           self.learner.gradient_steps_done, wall_s)
        self.last_log_step = self.env_steps
        return rows

    def _running(self) -> bool:
        return any(r.status == "running" for r in self.runs)

    def run(self) -> dict[str, Any]:
        """Train to total_steps; the summary of the first seed (all in ``summaries``)."""
        cfg = self.cfg
        self.log_event(f"start: {cfg.algorithm} {cfg.name}, from step {self.env_steps} to "
                       f"{cfg.total_steps}, {cfg.num_envs} ships a seed, torch "
                       f"{torch.__version__}")
        if self.init_actor is not None:
            self.log_event(f"actor from {self.init_actor['init_actor']} (sha256 "
                           f"{self.init_actor['weights_sha256']}), critic only for the first "
                           f"{cfg.ddpg.actor_warmup_steps} gradient steps")
        bar = self._progress_bar()
        clock = _Clock(self.env_steps)
        try:
            while self.env_steps < cfg.total_steps and self._running():
                self.collect()
                self.learn()
                if bar is not None:
                    bar.update(cfg.num_envs)
                vals = self.maybe_validate()
                if self.env_steps - self.last_log_step >= cfg.log_interval_steps or vals:
                    rows = self.log_rows(self.wall_offset + clock.elapsed(),
                                         *clock.lap(self.env_steps), vals)
                    _show(bar, rows, eta_s(self.env_steps, clock.elapsed(), cfg.total_steps,
                                           clock.mark))
                if (cfg.checkpoint_interval_steps > 0 and self.env_steps
                        % cfg.checkpoint_interval_steps < cfg.num_envs):
                    self.save_checkpoint(self.wall_offset + clock.elapsed())
        except NonFiniteLossError as exc:
            for r in self.runs:
                r.status = "stopped_nan"
            self.log_event(f"STOP: {exc}. The weights are no longer usable; nothing saved "
                           "after the last checkpoint.")
        finally:
            if bar is not None:
                bar.close()
        return self._finish(self.wall_offset + clock.elapsed(), clock)

    def _finish(self, wall: float, clock: "_Clock") -> dict[str, Any]:
        running = self._running()
        if running and self.env_steps - self.last_log_step > 0:
            self.log_rows(wall, *clock.lap(self.env_steps), None)
        if running and self.cfg.checkpoint_interval_steps > 0:
            self.save_checkpoint(wall)
        self.summaries = []
        for k, r in enumerate(self.runs):
            if r.status == "running":
                r.status = "completed"
            if r.status in ("completed", "stopped_nan"):
                self.summaries.append(r.finish(self.learner.actor_module(k), self.env_steps,
                                               self.learner.gradient_steps_done, wall))
            else:
                self.summaries.append(json.loads((r.run_dir / "summary.json").read_text()))
        return self.summaries[0]

    def _progress_bar(self):
        if not self.progress:
            return None
        from tqdm import tqdm
        # tqdm's own remaining time is left out: it extrapolates from the first steps (start-up,
        # then collecting without learning before learning_starts), whose pace is not the
        # run's; the postfix carries eta_s instead
        bar = tqdm(total=self.cfg.total_steps, initial=self.env_steps, unit="step",
                   dynamic_ncols=True, mininterval=1.0,
                   bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]")
        bar.set_postfix(eta="?")
        return bar


def eta_s(steps: int, elapsed_s: float, total_steps: int,
          mark: Optional[tuple[int, float]]) -> Optional[float]:
    """Seconds left to ``total_steps`` at the pace since ``mark`` (steps, elapsed s) [s].

    ``mark`` is the first log row of this process: the steps before it hold the start-up and
    the collection before ``learning_starts``, faster or slower than the run goes on. None
    (shown as '?') before a mark or while no step has been timed since it; 0 once done.
    """
    if steps >= total_steps:
        return 0.0
    if mark is None or steps <= mark[0] or elapsed_s <= mark[1]:
        return None
    return (total_steps - steps) * (elapsed_s - mark[1]) / (steps - mark[0])


def format_eta(seconds: Optional[float]) -> str:
    """An ETA as h:mm:ss or m:ss, '?' when unknown."""
    if seconds is None:
        return "?"
    m, sec = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h:d}:{m:02d}:{sec:02d}" if h else f"{m:d}:{sec:02d}"


class _Clock:
    """Wall time since the start, per-log-interval throughput, and ``mark``: (steps, elapsed
    s) at the first lap, from where :func:`eta_s` measures the pace."""

    def __init__(self, steps: int):
        self.t_start = self.t_last = time.perf_counter()
        self.steps_last = steps
        self.mark: Optional[tuple[int, float]] = None

    def elapsed(self) -> float:
        return time.perf_counter() - self.t_start

    def lap(self, steps: int) -> tuple[float, int]:
        now = time.perf_counter()
        out = (now - self.t_last, steps - self.steps_last)
        self.t_last, self.steps_last = now, steps
        if self.mark is None:
            self.mark = (steps, now - self.t_start)
        return out


def _show(bar, rows: list[dict[str, Any]], eta: Optional[float]) -> None:
    if bar is not None and rows:
        row = rows[0]
        bar.set_postfix(ret=f"{row['return_mean100']:.0f}",
                        succ=f"{100 * row['success_rate100']:.0f}%",
                        closs=f"{row['critic_loss']:.2f}", eta=format_eta(eta))


def _to_torch(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (torch.from_numpy(v) if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def _to_numpy(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (v.numpy() if torch.is_tensor(v) else v) for k, v in d.items()}


def _check_same_config(path: Path, saved: dict[str, Any], now: dict[str, Any]) -> None:
    """Refuse to resume with another config (total_steps may differ: a resume may extend)."""
    now = json.loads(json.dumps(now))
    if "algorithm" not in saved and now.get("algorithm") == "ddpg":
        # a DDPG checkpoint from before the algorithm choice (no algorithm/td3/sac keys)
        saved.update({k: now[k] for k in ("algorithm", "td3", "sac") if k in now})
    if isinstance(saved.get("ddpg"), dict):
        # a checkpoint from before the fine-tuning options: it started from a random actor
        saved["ddpg"].setdefault("init_actor", "")
        saved["ddpg"].setdefault("actor_warmup_steps", 0)
    saved.pop("total_steps", None)
    now.pop("total_steps", None)
    if saved != now:
        raise SystemExit(f"{path}: checkpoint was made with another config (differs in "
                         f"{_differing_keys(saved, now)}); refusing to resume (use a new "
                         "--run-dir)")


def _differing_keys(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    """The dotted keys whose values differ between two config dicts (sections opened)."""
    out = []
    for k in sorted(set(a) | set(b)):
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _differing_keys(x, y, f"{prefix}{k}.")
        elif x != y:
            out.append(f"{prefix}{k}")
    return out


def plot_training(csv_path: Path, png_path: Path, title: str = "") -> None:
    """The paper's Fig. 2 from log.csv: mean episode return (and success) and the losses."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return

    def col(k):
        return np.array([float(r[k]) if r.get(k, "") not in ("", None) else np.nan
                         for r in rows])

    x = col("env_steps") / 1e6
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax = axes[0]
    ax.plot(x, col("return_mean100"), color="C0", label="mean return (last 100 episodes)")
    ax.set_ylabel("episode return")
    ax2 = ax.twinx()
    ax2.plot(x, 100 * col("success_rate100"), color="C2", alpha=0.6, label="success %")
    ax2.set_ylabel("success [%]")
    ax2.set_ylim(-5, 105)
    ax.legend(loc="lower right")
    ax.set_title(title or "DDPG training")
    ax = axes[1]
    ax.plot(x, col("critic_loss"), color="C3", label="critic loss (TD MSE)")
    ax.set_yscale("log")
    ax.set_ylabel("critic loss")
    ax3 = ax.twinx()
    ax3.plot(x, col("actor_loss"), color="C1", label="actor loss (-Q)")
    ax3.set_ylabel("actor loss")
    ax.set_xlabel("environment steps [millions]")
    ax.legend(loc="upper left")
    ax3.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(png_path, dpi=90)
    plt.close(fig)


def _parse_args(argv: Optional[list[str]]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(REPO_ROOT / "training/configs/ddpg_paper.yaml"))
    ap.add_argument("--seed", type=int, default=None, help="override the config's seed")
    ap.add_argument("--seeds", type=int, nargs="+", default=None,
                    help="train these seeds at once (stacked networks), one run folder each")
    ap.add_argument("--total-steps", type=int, default=None)
    ap.add_argument("--run-dir", default=None,
                    help="default training/runs/<name>_s<seed>; with --seeds the parent "
                         "folder of the <name>_s<seed> folders (default training/runs)")
    ap.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    ap.add_argument("--no-progress", action="store_true")
    return ap.parse_args(argv)


def write_run_config(cfg: TrainConfig, run_dir: Path) -> None:
    """``config.yaml`` of a run folder: the resolved config."""
    run_dir.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    yaml.safe_dump(cfg.to_dict(), buf, sort_keys=False)
    (run_dir / "config.yaml").write_text(buf.getvalue())


def main(argv: Optional[list[str]] = None) -> int:
    args = _parse_args(argv)
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.seed is not None:
        cfg.seed = args.seed
    if args.total_steps is not None:
        cfg.total_steps = args.total_steps
    seeds = args.seeds or [cfg.seed]
    cfg.seed = seeds[0]
    runs = REPO_ROOT / "training" / "runs"
    if len(seeds) == 1:
        run_dir = Path(args.run_dir) if args.run_dir else runs / f"{cfg.name}_s{cfg.seed}"
        run_dirs = [run_dir]
    else:
        run_dir = Path(args.run_dir) if args.run_dir else runs
        run_dirs = [run_dir / f"{cfg.name}_s{s}" for s in seeds]
    if (run_dirs[0] / "checkpoint.pt").exists() and not args.resume:
        print(f"{run_dirs[0]} already holds a checkpoint: pass --resume or another --run-dir",
              file=sys.stderr)
        return 1
    for s, d in zip(seeds, run_dirs):
        write_run_config(dataclasses.replace(cfg, seed=s), d)
    try:
        trainer = Trainer(cfg, run_dir, progress=not args.no_progress, seeds=seeds,
                          run_dirs=run_dirs)
    except InitActorError as exc:
        print(ConfigError(args.config, "ddpg.init_actor", str(exc)), file=sys.stderr)
        return 2
    if args.resume:
        trainer.load_checkpoint()
    trainer.run()
    for summary in trainer.summaries:
        print(json.dumps({k: summary[k] for k in ("seed", "status", "env_steps", "wall_s",
                                                  "steps_per_s", "best")}, indent=2))
    if any(s["status"] == "stopped_nan" for s in trainer.summaries):
        print("training stopped: non-finite loss (see train.log)", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
