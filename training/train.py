"""Train the DDPG path-following agent (paper section 4) in-process, no ROS graph.

    python -m training.train --config training/configs/ddpg_paper.yaml [--seed 1]
        [--run-dir training/runs/<name>_s<seed>] [--resume] [--total-steps N] [--no-progress]

Writes into the run folder: ``config.yaml`` (the resolved config), ``log.csv`` (one row per
``log_interval_steps``), ``train.log`` (events: validation, lock warnings, stop reasons),
``returns_loss.png`` (the paper's Fig. 2: episode returns and losses), ``checkpoint.pt``
(latest full state for ``--resume``; large, not for the repository), ``policy_final.*`` and
``policy_best.*`` (actor weights, safetensors + JSON) and ``summary.json``.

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
import io
import json
import math
import subprocess
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch
import yaml

from training.config import TrainConfig, load_config
from training.ddpg import DDPGLearner, NonFiniteLossError
from training.env import BatchedShipEnv
from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.policy import save_policy
from training.validation import mdp_success_rate, run_paths, validation_paths

REPO_ROOT = Path(__file__).resolve().parents[1]
CSV_FIELDS = ("env_steps", "episodes", "return_mean100", "success_rate100", "missed_rate100",
              "ep_len_mean100", "critic_loss", "actor_loss", "q_mean", "actor_preact_abs",
              "actor_saturated_frac", "gradient_steps", "val_success", "val_all_completed",
              "val_rms_cte_L", "val_mean_abs_rudder_deg", "lock_suspected", "steps_per_s",
              "wall_s")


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


def policy_metadata(cfg: TrainConfig, extra: Optional[dict] = None) -> dict[str, Any]:
    """Metadata stored beside the actor weights (observation, controller, config, commit)."""
    meta = {
        "name": cfg.name,
        "observation": cfg.env.observation_spec.to_dict(),
        "action": {"definition": "delta_c_rad = tanh(actor(obs)) * action_scale_rad",
                   "limit_deg": math.degrees(cfg.ddpg.action_scale_rad)},
        "dt_nd": cfg.env.dt_nd,
        "controller": {"switch_radius_L": cfg.controller.switch_radius_L,
                       "final_radius_L": cfg.controller.final_radius_L},
        "config": cfg.to_dict(),
        "git_commit": git_commit(),
        "git_dirty": git_dirty(),
    }
    if extra:
        meta.update(extra)
    return meta


class Trainer:
    """Owns env, learner, logs and the selection snapshot; ``run()`` trains to total_steps."""

    def __init__(self, cfg: TrainConfig, run_dir: Path, progress: bool = True):
        torch.set_num_threads(1)
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.progress = progress
        self.env = BatchedShipEnv(cfg.env, cfg.num_envs, seed=cfg.seed)
        self.learner = DDPGLearner(cfg.env.observation_spec.size, cfg.ddpg, seed=cfg.seed)
        self.env.reset()
        self.env_steps = 0
        self.episodes = 0
        self.pending_updates = 0.0
        self.recent = deque(maxlen=100)          # (return, success, missed, length)
        self.last_log_step = 0
        self.last_val_step = 0
        self.best: Optional[dict[str, Any]] = None    # selection record
        self.lock_reported = False
        self.rows: list[dict[str, Any]] = []
        self.wall_offset = 0.0
        self._val_paths = validation_paths(cfg.validation)

    # -- logs -----------------------------------------------------------------------------
    def log_event(self, text: str) -> None:
        line = f"[{self.env_steps:>9d}] {text}"
        with open(self.run_dir / "train.log", "a") as f:
            f.write(line + "\n")
        if self.progress:
            from tqdm import tqdm
            tqdm.write(line)

    def _write_csv(self) -> None:
        with open(self.run_dir / "log.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            w.writeheader()
            for r in self.rows:
                w.writerow({k: r.get(k, "") for k in CSV_FIELDS})

    # -- validation ------------------------------------------------------------------------
    def validate(self) -> dict[str, Any]:
        v = self.cfg.validation
        actor = self.learner.actor
        actor.eval()
        sr = mdp_success_rate(actor, self.cfg.env, v.n_episodes, seed=v.seed + 1)
        spec = self.cfg.env.observation_spec
        c = self.cfg.controller
        paths = run_paths(lambda: DDPGController(actor, spec, None, c.switch_radius_L,
                                                 c.final_radius_L), self._val_paths)
        actor.train()
        res = {"env_steps": self.env_steps, "success_rate": sr["success_rate"],
               "all_completed": paths["all_completed"], "n_completed": paths["n_completed"],
               "rms_cte_L": paths["rms_cte_L"], "max_cte_L": paths["max_cte_L"],
               "mean_abs_rudder_deg": paths["mean_abs_rudder_deg"],
               "rudder_rate_rms_deg_s": paths["rudder_rate_rms_deg_s"]}
        qualifies = res["success_rate"] >= v.min_success
        key = (-res["n_completed"], res["rms_cte_L"])
        better = qualifies and (self.best is None
                                or key < (-self.best["n_completed"], self.best["rms_cte_L"]))
        if v.keep_snapshots:
            save_policy(actor, self.run_dir / "snapshots" / f"step_{self.env_steps:08d}",
                        policy_metadata(self.cfg, {"training": {"seed": self.cfg.seed,
                                                                "validation": res}}))
        if better:
            self.best = dict(res)
            save_policy(actor, self.run_dir / "policy_best",
                        policy_metadata(self.cfg, {"training": {"seed": self.cfg.seed,
                                                                "selected": res}}))
        self.log_event(
            f"validation: success {res['success_rate']:.2f}, paths {res['n_completed']}/"
            f"{len(self._val_paths)}, rms cte {res['rms_cte_L']:.3f} L, mean |rudder| "
            f"{res['mean_abs_rudder_deg']:.1f} deg{'  <- best' if better else ''}")
        return res

    # -- checkpoint -------------------------------------------------------------------------
    def save_checkpoint(self, wall_s: float) -> None:
        env_sd = self.env.state_dict()
        sd = {
            "learner": self.learner.state_dict(),
            "env": {k: (torch.from_numpy(v) if isinstance(v, np.ndarray) else v)
                    for k, v in env_sd.items()},
            "env_steps": self.env_steps, "episodes": self.episodes,
            "pending_updates": self.pending_updates, "recent": [list(r) for r in self.recent],
            "last_log_step": self.last_log_step, "last_val_step": self.last_val_step,
            "best": json.dumps(self.best), "lock_reported": self.lock_reported,
            "rows": json.dumps(self.rows), "wall_s": wall_s,
            "config": json.dumps(self.cfg.to_dict()),
        }
        tmp = self.run_dir / "checkpoint.pt.tmp"
        torch.save(sd, tmp)
        tmp.replace(self.run_dir / "checkpoint.pt")

    def load_checkpoint(self) -> None:
        path = self.run_dir / "checkpoint.pt"
        sd = torch.load(path, weights_only=True)
        saved = json.loads(sd["config"])
        now = json.loads(json.dumps(self.cfg.to_dict()))
        saved.pop("total_steps", None)
        now.pop("total_steps", None)        # resuming may extend the run
        if saved != now:
            diff = sorted(k for k in set(saved) | set(now) if saved.get(k) != now.get(k))
            raise SystemExit(f"{path}: checkpoint was made with another config (differs in "
                             f"{diff}); refusing to resume (use a new --run-dir)")
        self.learner.load_state_dict(sd["learner"])
        self.env.load_state_dict({k: (v.numpy() if torch.is_tensor(v) else v)
                                  for k, v in sd["env"].items()})
        self.env_steps = int(sd["env_steps"])
        self.episodes = int(sd["episodes"])
        self.pending_updates = float(sd["pending_updates"])
        self.recent = deque((tuple(r) for r in sd["recent"]), maxlen=100)
        self.last_log_step = int(sd["last_log_step"])
        self.last_val_step = int(sd["last_val_step"])
        self.best = json.loads(sd["best"])
        self.lock_reported = bool(sd["lock_reported"])
        self.rows = json.loads(sd["rows"])
        self.wall_offset = float(sd["wall_s"])
        self.log_event(f"resumed from {path}")

    # -- main loop --------------------------------------------------------------------------
    def _log_row(self, wall_s: float, dt_s: float, dsteps: int, val: Optional[dict]) -> None:
        cfg = self.cfg
        st = self.learner.pop_stats()
        rec = np.array(self.recent, dtype=float) if self.recent else np.full((1, 4), np.nan)
        row = {"env_steps": self.env_steps, "episodes": self.episodes,
               "return_mean100": float(rec[:, 0].mean()),
               "success_rate100": float(rec[:, 1].mean()),
               "missed_rate100": float(rec[:, 2].mean()),
               "ep_len_mean100": float(rec[:, 3].mean()),
               "steps_per_s": dsteps / max(dt_s, 1e-9), "wall_s": wall_s}
        row.update({k: st[k] for k in ("critic_loss", "actor_loss", "q_mean", "actor_preact_abs",
                                       "actor_saturated_frac", "gradient_steps")})
        if val is not None:
            row.update({"val_success": val["success_rate"],
                        "val_all_completed": int(val["all_completed"]),
                        "val_rms_cte_L": val["rms_cte_L"],
                        "val_mean_abs_rudder_deg": val["mean_abs_rudder_deg"]})
        lock = (self.env_steps >= cfg.lock_check_after_steps
                and row["success_rate100"] == 0.0
                and row["actor_saturated_frac"] >= cfg.lock_saturation_frac)
        row["lock_suspected"] = int(lock)
        if lock and not self.lock_reported:
            self.log_event(
                f"LOCK suspected: success 0 % over the last 100 episodes and "
                f"{100 * row['actor_saturated_frac']:.0f} % of actor outputs saturated "
                f"(mean |pre-tanh| {row['actor_preact_abs']:.1f}): rudder pinned at +-35 deg, "
                "the ship circles. See training/README.md (observation scaling, "
                "actor_preact_penalty).")
            self.lock_reported = True
        self.rows.append(row)
        self._write_csv()
        return row

    def run(self) -> dict[str, Any]:
        cfg = self.cfg
        n = cfg.num_envs
        lrn = self.learner
        env = self.env
        dc = cfg.ddpg
        per_step_updates = n / dc.train_every_transitions
        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=cfg.total_steps, initial=self.env_steps, unit="step",
                       dynamic_ncols=True, mininterval=1.0)
        t_start = time.perf_counter()
        t_last, steps_last = t_start, self.env_steps
        status = "completed"
        try:
            while self.env_steps < cfg.total_steps:
                obs_t = torch.from_numpy(env.obs)
                a, _pre = lrn.act(obs_t, explore=True)
                next_obs, rew, term, trunc, info = env.step(a.numpy()[:, 0])
                lrn.buffer.add(obs_t, a, torch.from_numpy(rew), torch.from_numpy(next_obs),
                               torch.from_numpy(term))
                self.env_steps += n
                ended = np.flatnonzero(term | trunc)
                for i in ended:
                    self.recent.append((float(info["episode_return"][i]),
                                        float(info["success"][i]), float(info["missed"][i]),
                                        float(info["episode_length"][i])))
                self.episodes += len(ended)
                if lrn.buffer.size >= dc.learning_starts:
                    self.pending_updates += per_step_updates
                    while self.pending_updates >= 1.0:
                        for _ in range(dc.gradient_steps):
                            lrn.gradient_step()
                        self.pending_updates -= 1.0
                if bar is not None:
                    bar.update(n)
                val = None
                if (self.env_steps - self.last_val_step >= cfg.validation.interval_steps
                        and self.env_steps >= cfg.validation.start_after_steps):
                    val = self.validate()
                    self.last_val_step = self.env_steps
                if self.env_steps - self.last_log_step >= cfg.log_interval_steps or val:
                    now = time.perf_counter()
                    row = self._log_row(self.wall_offset + now - t_start, now - t_last,
                                        self.env_steps - steps_last, val)
                    t_last, steps_last = now, self.env_steps
                    self.last_log_step = self.env_steps
                    if bar is not None:
                        bar.set_postfix(ret=f"{row['return_mean100']:.0f}",
                                        succ=f"{100 * row['success_rate100']:.0f}%",
                                        closs=f"{row['critic_loss']:.2f}")
                    if row["lock_suspected"] and cfg.stop_on_lock:
                        status = "stopped_lock"
                        break
                if (cfg.checkpoint_interval_steps > 0 and self.env_steps
                        % cfg.checkpoint_interval_steps < n):
                    self.save_checkpoint(self.wall_offset + time.perf_counter() - t_start)
        except NonFiniteLossError as exc:
            status = "stopped_nan"
            self.log_event(f"STOP: {exc}. The weights are no longer usable; nothing saved "
                           "after the last checkpoint.")
        finally:
            if bar is not None:
                bar.close()
        wall = self.wall_offset + time.perf_counter() - t_start
        if status != "stopped_nan":
            if self.env_steps - self.last_log_step > 0:
                self._log_row(wall, time.perf_counter() - t_last, self.env_steps - steps_last,
                              None)
            save_policy(lrn.actor, self.run_dir / "policy_final",
                        policy_metadata(cfg, {"training": {"seed": cfg.seed,
                                                           "env_steps": self.env_steps}}))
            if cfg.checkpoint_interval_steps > 0:
                self.save_checkpoint(wall)
        try:
            plot_training(self.run_dir / "log.csv", self.run_dir / "returns_loss.png",
                          title=f"{cfg.name} seed {cfg.seed}")
        except Exception as exc:  # plotting must never lose a run
            self.log_event(f"plot failed: {exc}")
        summary = {"status": status, "env_steps": self.env_steps, "episodes": self.episodes,
                   "wall_s": wall, "steps_per_s": (self.env_steps / wall if wall > 0 else 0.0),
                   "gradient_steps": lrn.gradient_steps_done, "best": self.best,
                   "last_row": self.rows[-1] if self.rows else None, "seed": cfg.seed}
        (self.run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        return summary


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


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(REPO_ROOT / "training/configs/ddpg_paper.yaml"))
    ap.add_argument("--seed", type=int, default=None, help="override the config's seed")
    ap.add_argument("--total-steps", type=int, default=None)
    ap.add_argument("--run-dir", default=None,
                    help="default training/runs/<name>_s<seed>")
    ap.add_argument("--resume", action="store_true", help="continue from run-dir/checkpoint.pt")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    if args.seed is not None:
        cfg.seed = args.seed
    if args.total_steps is not None:
        cfg.total_steps = args.total_steps
    run_dir = Path(args.run_dir) if args.run_dir else \
        REPO_ROOT / "training" / "runs" / f"{cfg.name}_s{cfg.seed}"
    if (run_dir / "checkpoint.pt").exists() and not args.resume:
        print(f"{run_dir} already holds a checkpoint: pass --resume or another --run-dir",
              file=sys.stderr)
        return 1
    run_dir.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    yaml.safe_dump(cfg.to_dict(), buf, sort_keys=False)
    (run_dir / "config.yaml").write_text(buf.getvalue())
    trainer = Trainer(cfg, run_dir, progress=not args.no_progress)
    if args.resume:
        trainer.load_checkpoint()
    summary = trainer.run()
    print(json.dumps({k: summary[k] for k in ("status", "env_steps", "wall_s", "steps_per_s",
                                              "best")}, indent=2))
    if summary["status"] == "stopped_nan":
        print("training stopped: non-finite loss (see train.log)", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
