"""Imitation of the NMPC by a preview policy: behaviour cloning on noise-perturbed expert
rollouts, then DAgger rounds; the policy file RL fine-tuning starts from (no rclpy).

    python -m training.imitation --config training/configs/imitation_preview.yaml \\
        [--rounds N] [--run-dir DIR] [--expert-states N] [--dagger-states N] [--epochs N]

1. Expert data: ``data.num_envs`` ships sail training paths of the base config's env
   (``base_config``: the path generator ``env.path_kind: mixed`` and the sea randomisation of
   the preview configs) through its batched environment, which builds the preview
   observation (``kcs_drl_agent.observation``, the one implementation). One NMPC
   (``kcs_nmpc.nmpc.NMPCController``, config ``expert``) follows each ship. The ship is driven
   by the NMPC's command plus Gaussian noise (``data.noise_sigma_deg``); the label of a
   visited state is the NMPC's un-noised decision there, given the command the ship really
   held (``applied_command_rad``), scaled to the actor's action a = delta_c / action_scale.
2. Behaviour cloning: the policies' actor (``kcs_drl_agent.policy.Actor``, the base config's
   ``ddpg.actor_hidden`` / ``activation``) fitted by MSE of tanh(actor) to the labels, Adam,
   seeded; a validation split by episode (``fit.validation_fraction``); the epoch of the
   lowest validation MSE is kept.
3. DAgger (Ross, Gordon and Bagnell, AISTATS 2011): round i drives with the expert at each
   decision with probability beta_i = ``dagger.beta`` ** i, else with the cloned policy (plus
   ``dagger.noise_sigma_deg``), labels every visited state with the NMPC, aggregates the
   data and fits anew.
4. After each fit: ``policy_round<i>.*`` (safetensors + JSON as the trainers write, with
   ``imitation``: config, seed, the per-round figures), evaluated on the base config's
   validation paths and MDP episodes (``training.train.validation_figures``); ``policy_best``
   the round of the base config's selection rule (always one: see ``_rank``),
   ``policy_final`` the last round; ``summary.json``,
   ``dataset.npz``, ``config.yaml``, ``imitation.log``.

Rollout seeds: round i of seed k (``--seed``, else the file's) draws its paths from
``data.seed + 100 k + i`` and its sea from that plus ``SEA_SEED_OFFSET``; none may be a
held-out seed (``training.evaluation.heldout``), checked.
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.imitation",
          file=sys.stderr)
    sys.exit(2)

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
import torch
import yaml
from pydantic import BaseModel, ConfigDict, Field

from kcs_common.config_io import ConfigError, read_yaml_file, validate
from kcs_drl_agent.policy import Actor, save_policy
from kcs_nmpc.nmpc import NMPCConfig, NMPCController
from training.config import TrainConfig, load_config
from training.envs.paper_mdp import BatchedShipEnv, EnvConfig
from training.evaluation.heldout import HELDOUT_SEEDS, check_heldout
from training.evaluation.validation import run_paths, selection_key, validation_paths
from training.train import policy_metadata, repo_path, use_one_core, validation_figures

REPO_ROOT = Path(__file__).resolve().parents[1]
#: the sea generator's seed of a round is its path seed plus this
SEA_SEED_OFFSET = 1_000_000
#: the path seeds of seed k start at data.seed + SEED_STRIDE * k (room for 99 DAgger rounds)
SEED_STRIDE = 100
MAX_CONFIG_BYTES = 64 * 1024   #: largest imitation config file read [bytes]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class DataSection(_Section):
    """``data``: the expert rollouts (round 0)."""
    num_envs: int = Field(16, ge=1)               # ships sailed side by side
    states: int = Field(20_000, ge=1)             # labelled states of round 0
    noise_sigma_deg: float = Field(4.0, ge=0.0)   # Gaussian noise on the applied command [deg]
    seed: int = Field(31_000, ge=0)               # path seed of round 0 (round i: + i)


class DaggerSection(_Section):
    """``dagger``: the rounds after behaviour cloning."""
    rounds: int = Field(2, ge=0)
    states_per_round: int = Field(10_000, ge=1)
    beta: float = Field(0.5, ge=0.0, le=1.0)      # round i: expert share beta ** i
    noise_sigma_deg: float = Field(0.0, ge=0.0)   # noise on the driving command [deg]


class FitSection(_Section):
    """``fit``: the regression of the actor on the labels."""
    epochs: int = Field(40, ge=1)
    batch_size: int = Field(256, ge=1)
    learning_rate: float = Field(1e-3, gt=0.0)
    validation_fraction: float = Field(0.1, gt=0.0, lt=1.0)   # share of episodes held back


class ImitationFile(_Section):
    """An imitation config file (``training/configs/imitation_*.yaml``)."""
    name: str = "imitation_preview"
    seed: int = Field(0, ge=0)       # network init, validation split, noise and mixing draws
    base_config: str = "training/configs/sac_preview.yaml"
    expert: dict[str, Any] = Field(default_factory=dict)     # NMPCConfig fields
    data: DataSection = Field(default_factory=DataSection)
    dagger: DaggerSection = Field(default_factory=DaggerSection)
    fit: FitSection = Field(default_factory=FitSection)


@dataclass
class ImitationConfig:
    """The validated file, the base training config it draws on and the expert's config."""
    file: ImitationFile
    train: TrainConfig
    expert: NMPCConfig
    source: str = "<dict>"

    def to_dict(self) -> dict[str, Any]:
        return {**self.file.model_dump(), "expert_resolved": self.expert.to_dict()}


def expert_config(overrides: dict[str, Any], env: EnvConfig, source: str) -> NMPCConfig:
    """The NMPC of the labels: its defaults, the circles of acceptance of the env's paths
    (a mixed path's chords are shorter than the NMPC's default 2 L), then ``overrides``."""
    known = {f.name for f in dataclasses.fields(NMPCConfig)}
    for key in overrides:
        if key not in known:
            raise ConfigError(source, f"expert.{key}", f"unknown key; known: {sorted(known)}")
    values = {"switch_radius_L": env.switch_radius_L, "final_radius_L": env.goal_radius_L,
              **overrides}
    try:
        return NMPCConfig(**values)
    except (TypeError, ValueError) as exc:
        head, _, rest = str(exc).partition(" ")
        field = f"expert.{head}" if head in known else "expert"
        raise ConfigError(source, field, str(exc)) from None


def config_from_dict(data: Any, source: str = "<dict>",
                     train: Optional[TrainConfig] = None) -> ImitationConfig:
    """ImitationConfig of a mapping; ``train`` replaces the file's ``base_config`` (tests).
    ConfigError "file: field 'x.y': problem" for a bad key or value."""
    f = validate(ImitationFile, {} if data is None else data, source)
    if train is None:
        base = repo_path(f.base_config)
        if not base.is_file():
            raise ConfigError(source, "base_config", f"no such file: {base}")
        train = load_config(base)
    if train.env.observation_kind != "preview" or train.env.action_spec.residual:
        raise ConfigError(source, "base_config", "needs env.observation_kind: preview and "
                                                 "the absolute action mode")
    train = dataclasses.replace(train, name=f.name, seed=f.seed)
    cfg = ImitationConfig(f, train, expert_config(f.expert, train.env, source), source)
    check_rollout_seeds(cfg, source)
    return cfg


def rollout_seeds(cfg: ImitationConfig, round_index: int) -> tuple[int, int]:
    """(path seed, sea seed) of round ``round_index`` (module doc): each seed of a group
    sails its own paths and seas (seed 0 draws from ``data.seed`` itself)."""
    path_seed = cfg.file.data.seed + SEED_STRIDE * cfg.file.seed + round_index
    return path_seed, path_seed + SEA_SEED_OFFSET


def check_rollout_seeds(cfg: ImitationConfig, source: str = "<dict>") -> None:
    """ConfigError naming ``data.seed`` when a round would draw from a held-out seed."""
    used = {s for r in range(cfg.file.dagger.rounds + 1) for s in rollout_seeds(cfg, r)}
    shared = sorted(used & set(HELDOUT_SEEDS.values()))
    if shared:
        raise ConfigError(source, "data.seed", f"the rollouts would use held-out seed(s) "
                                               f"{shared} (training/evaluation/heldout.py)")


def load_imitation_config(path: str | Path) -> ImitationConfig:
    """Read an imitation config file (size limit, no key twice); ConfigError on a problem."""
    return config_from_dict(read_yaml_file(path, MAX_CONFIG_BYTES), str(path))


# -- the data ----------------------------------------------------------------------------------
@dataclass
class Dataset:
    """Labelled states: scaled preview observations (n, obs) float32, the expert's actions
    ``label`` (n,) and the applied ones ``applied`` (n,) float64 [normalised, a = delta_c /
    scale; float64 so that a rollout replays exactly],
    the ship states (n, 7) (kcs_sim.model layout), episode ids and round numbers (n,)."""
    obs: np.ndarray
    label: np.ndarray
    applied: np.ndarray
    state: np.ndarray
    episode: np.ndarray
    round: np.ndarray

    def __len__(self) -> int:
        return len(self.label)

    def extend(self, other: "Dataset") -> "Dataset":
        """The aggregate of both (DAgger's D <- D u D_i)."""
        return Dataset(*(np.concatenate((getattr(self, f.name), getattr(other, f.name)))
                         for f in dataclasses.fields(self)))

    def save(self, path: Path) -> None:
        np.savez_compressed(path, **dataclasses.asdict(self))


class ExpertLabeller:
    """One NMPC per ship of a batched env, each following its ship's path from the ship's
    episode start; its decision at a ship's state is that state's label."""

    def __init__(self, cfg: NMPCConfig, n: int):
        self.ctrls = [NMPCController(cfg) for _ in range(n)]

    def reset(self, env: BatchedShipEnv, rows: Any) -> None:
        for i in rows:
            self.ctrls[i].reset(env.paths[i], env.states[i])

    def label_rad(self, env: BatchedShipEnv) -> np.ndarray:
        """Each NMPC's command [rad] at its ship's state, told the command the ship held
        over the step just made (noise or the learner may have changed it)."""
        return np.array([c.act(env.states[i], env.cfg.dt_nd,
                               applied_command_rad=float(env.last_command_rad[i]))
                         for i, c in enumerate(self.ctrls)])

    def report(self) -> dict[str, Any]:
        cpu = np.concatenate([c.stats.decision_cpu_s for c in self.ctrls])
        return {"nmpc_decisions": int(sum(c.stats.decisions for c in self.ctrls)),
                "nmpc_fallbacks": int(sum(c.stats.fallback_count for c in self.ctrls)),
                "nmpc_decision_cpu_ms_median": float(np.median(cpu) * 1e3) if len(cpu) else None}


def rollout_env(cfg: ImitationConfig, round_index: int) -> BatchedShipEnv:
    """The batched env of a round: the base config's env, its sea drawn from the round's sea
    seed, its paths from the round's path seed, episodes restarting as they end."""
    path_seed, sea_seed = rollout_seeds(cfg, round_index)
    env_cfg = cfg.train.env
    if env_cfg.sea is not None:
        env_cfg = dataclasses.replace(env_cfg, sea={**env_cfg.sea, "seed": sea_seed})
    env = BatchedShipEnv(env_cfg, cfg.file.data.num_envs, seed=path_seed)
    env.reset()
    return env


def driving_actions(label: np.ndarray, policy_a: Optional[np.ndarray], beta: float,
                    noise_sigma: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(applied actions, expert drove) (n,): per ship the expert's action with probability
    ``beta`` (always without a policy), else the policy's, plus N(0, noise_sigma) [normalised],
    clipped to [-1, 1]."""
    expert = np.ones(len(label), bool) if policy_a is None else rng.uniform(size=len(label)) < beta
    drive = label if policy_a is None else np.where(expert, label, policy_a)
    if noise_sigma > 0:
        drive = drive + noise_sigma * rng.standard_normal(len(label))
    return np.clip(drive, -1.0, 1.0), expert


@torch.no_grad()
def collect(cfg: ImitationConfig, round_index: int, n_states: int,
            policy: Optional[Actor] = None, beta: float = 1.0, noise_sigma_deg: float = 0.0,
            rng: Optional[np.random.Generator] = None) -> tuple[Dataset, dict[str, Any]]:
    """``n_states`` labelled states of round ``round_index`` (module doc, steps 1 and 3):
    the expert alone (``policy`` None) or mixed with ``policy`` by ``beta``."""
    rng = np.random.default_rng([cfg.file.seed, round_index]) if rng is None else rng
    env = rollout_env(cfg, round_index)
    experts = ExpertLabeller(cfg.expert, env.n)
    experts.reset(env, range(env.n))
    scale = cfg.train.ddpg.action_scale_rad
    noise = math.radians(noise_sigma_deg) / scale
    episode = np.arange(env.n) + round_index * 10_000_000       # ids unique over the rounds
    rows: list[tuple] = []
    n_expert, t0, c0 = 0, time.perf_counter(), time.process_time()
    while len(rows) * env.n < n_states:
        obs = env.obs.copy()
        label = np.clip(experts.label_rad(env) / scale, -1.0, 1.0)
        pol = None if policy is None else policy(torch.from_numpy(obs)).numpy()[:, 0]
        applied, expert = driving_actions(label, pol, beta, noise, rng)
        rows.append((obs, label, applied, env.states.copy(), episode.copy()))
        n_expert += int(expert.sum())
        _, _, term, trunc, _ = env.step(applied)
        ended = np.flatnonzero(term | trunc)
        experts.reset(env, ended)
        episode[ended] = episode.max() + 1 + np.arange(len(ended))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    cols = [np.concatenate(c)[:n_states] for c in zip(*rows)]
    data = Dataset(*cols, np.full(len(cols[1]), round_index, dtype=np.int16))
    stats = {"states": len(data), "episodes": int(len(np.unique(data.episode))),
             "rollout_wall_s": wall, "wall_s_per_labelled_state": wall / max(len(data), 1),
             "cpu_s_per_labelled_state": cpu / max(len(data), 1),
             "expert_share": n_expert / max(len(rows) * env.n, 1), "beta": beta,
             "label_applied_rms_deg": float(np.degrees(scale) * np.sqrt(np.mean(
                 (data.label - data.applied) ** 2))), **experts.report()}
    return data, stats


# -- behaviour cloning -------------------------------------------------------------------------
def split_by_episode(episode: np.ndarray, fraction: float, rng: np.random.Generator
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(train rows, validation rows): about ``fraction`` of the episodes (at least one, and
    never all where there are two or more) held back whole, since a ship's consecutive
    states are nearly alike and would leak into a row-wise split."""
    ids = np.unique(episode)
    n_val = min(max(1, int(round(fraction * len(ids)))), max(len(ids) - 1, 1))
    val_ids = rng.choice(ids, size=n_val, replace=False)
    is_val = np.isin(episode, val_ids)
    if is_val.all():                      # one episode only: hold back its last tenth
        is_val = np.arange(len(episode)) >= int(0.9 * len(episode))
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


def new_actor(cfg: TrainConfig, obs_size: int, seed: int) -> Actor:
    """The policies' actor of the base config's shape, initialised from ``seed``."""
    torch.manual_seed(seed)
    d = cfg.ddpg
    return Actor(obs_size, d.actor_hidden, d.activation, d.action_scale_rad)


def fit_actor(data: Dataset, fit: FitSection, train_cfg: TrainConfig, seed: int
              ) -> tuple[Actor, dict[str, Any]]:
    """Behaviour cloning (module doc, step 2): the actor of the lowest validation MSE of
    tanh(actor(obs)) against the labels [normalised action units], and the fit's figures."""
    use_one_core()      # as the trainers: one torch thread, deterministic and not contended
    t0 = time.perf_counter()
    rng = np.random.default_rng([seed, 7])
    tr, va = split_by_episode(data.episode, fit.validation_fraction, rng)
    x = torch.from_numpy(data.obs)
    y = torch.from_numpy(data.label.astype(np.float32)).reshape(-1, 1)
    x_tr, y_tr, x_va, y_va = x[tr], y[tr], x[va], y[va]
    actor = new_actor(train_cfg, data.obs.shape[1], seed)
    opt = torch.optim.Adam(actor.parameters(), lr=fit.learning_rate)
    gen = torch.Generator().manual_seed(seed)
    best = (math.inf, 0, None)
    train_mse = math.nan
    for epoch in range(fit.epochs):
        perm = torch.randperm(len(tr), generator=gen)
        total = 0.0
        for start in range(0, len(tr), fit.batch_size):
            idx = perm[start:start + fit.batch_size]
            loss = (actor(x_tr[idx]) - y_tr[idx]).square().mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        train_mse = total / len(tr)
        with torch.no_grad():
            val_mse = float((actor(x_va) - y_va).square().mean())
        if val_mse < best[0]:
            best = (val_mse, epoch, {k: v.clone() for k, v in actor.state_dict().items()})
    actor.load_state_dict(best[2])
    actor.eval()
    scale_deg = math.degrees(train_cfg.ddpg.action_scale_rad)
    return actor, {"train_states": int(len(tr)), "validation_states": int(len(va)),
                   "last_train_mse": train_mse, "validation_mse": best[0],
                   "validation_rms_deg": math.sqrt(best[0]) * scale_deg,
                   "best_epoch": best[1], "epochs": fit.epochs,
                   "fit_wall_s": time.perf_counter() - t0}


# -- the rounds --------------------------------------------------------------------------------
def imitation_metadata(cfg: ImitationConfig, rounds: list[dict[str, Any]],
                       expert_val: Optional[dict[str, Any]]) -> dict[str, Any]:
    """The policy JSON's entries beyond the trainers' (``training.train.policy_metadata``)."""
    return {"algorithm": "imitation",
            "imitation": {"method": "behaviour cloning of the NMPC on noise-perturbed "
                                    "rollouts, then DAgger rounds (Ross, Gordon, Bagnell 2011)",
                          "config": cfg.to_dict(), "seed": cfg.file.seed,
                          "expert_validation": expert_val, "rounds": rounds},
            "training": {"seed": cfg.file.seed, "round": rounds[-1]["round"],
                         "validation": rounds[-1]["validation"]}}


def expert_validation(cfg: ImitationConfig, paths: list) -> dict[str, Any]:
    """The NMPC itself on the validation paths: the figures the clone is compared with."""
    res = run_paths(lambda: NMPCController(cfg.expert), paths)
    return {k: res[k] for k in ("n_completed", "all_completed", "rms_cte_L", "max_cte_L",
                                "mean_abs_rudder_deg", "rudder_rate_rms_deg_s")}


def _round_data(cfg: ImitationConfig, r: int, policy: Optional[Actor]
                ) -> tuple[Dataset, dict[str, Any]]:
    """Round r's new labelled states: the noisy expert (r = 0) or DAgger's mixture."""
    if r == 0:
        return collect(cfg, 0, cfg.file.data.states, None, 1.0, cfg.file.data.noise_sigma_deg)
    d = cfg.file.dagger
    return collect(cfg, r, d.states_per_round, policy, d.beta ** r, d.noise_sigma_deg)


def run_imitation(cfg: ImitationConfig, run_dir: Path,
                  log: Callable[[str], None] = print) -> dict[str, Any]:
    """Rounds 0 (behaviour cloning) to ``dagger.rounds``; writes the run folder (module doc)
    and returns the summary."""
    use_one_core()
    run_dir.mkdir(parents=True, exist_ok=True)
    paths = validation_paths(cfg.train.validation)
    expert_val = expert_validation(cfg, paths)
    log(f"expert on the validation paths: {_brief(expert_val)}")
    data, actor, best, rounds = None, None, None, []
    for r in range(cfg.file.dagger.rounds + 1):
        new, stats = _round_data(cfg, r, actor)
        data = new if data is None else data.extend(new)
        actor, fit = fit_actor(data, cfg.file.fit, cfg.train, cfg.file.seed)
        t0 = time.perf_counter()
        val = {"env_steps": int(len(data)), **validation_figures(actor, cfg.train, paths)}
        rounds.append({"round": r, "kind": "bc" if r == 0 else "dagger", "rollout": stats,
                       "dataset_states": int(len(data)), "fit": fit, "validation": val,
                       "validation_wall_s": time.perf_counter() - t0})
        meta = policy_metadata(cfg.train, imitation_metadata(cfg, rounds, expert_val))
        save_policy(actor, run_dir / f"policy_round{r}", meta)
        if best is None or _rank(val, cfg.train) < _rank(best, cfg.train):
            best = val
            save_policy(actor, run_dir / "policy_best", meta)
        log(f"round {r}: +{stats['states']} states ({stats['cpu_s_per_labelled_state'] * 1e3:.2f}"
            f" ms CPU each), {len(data)} in all; fit val rms {fit['validation_rms_deg']:.2f} deg; "
            f"{_brief(val)}{'  <- best' if best is val else ''}")
    save_policy(actor, run_dir / "policy_final", meta)
    data.save(run_dir / "dataset.npz")
    summary = {"status": "completed", "seed": cfg.file.seed, "best": best,
               "best_qualifies": bool(best["success_rate"] >= cfg.train.validation.min_success),
               "expert_validation": expert_val, "rounds": rounds,
               "dataset_states": int(len(data))}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _rank(res: dict[str, Any], train: TrainConfig) -> tuple:
    """A round's rank (lower is better): the base config's selection key, rounds that
    qualify (MDP success >= ``validation.min_success``) first. Unlike the trainer's, some
    round is always selected: fine-tuning needs a start (``best_qualifies`` in the summary)."""
    v = train.validation
    return (res["success_rate"] < v.min_success,
            *selection_key(res, v.selection_rule, v.selection_rudder_weight_L_per_deg))


def _brief(res: dict[str, Any]) -> str:
    return (f"paths {res['n_completed']} completed, rms {res['rms_cte_L']:.3f} L, mean "
            f"|rudder| {res['mean_abs_rudder_deg']:.1f} deg"
            + (f", MDP success {res['success_rate']:.2f}" if "success_rate" in res else ""))


# -- the command -------------------------------------------------------------------------------
def _parse_args(argv: Optional[list[str]]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(REPO_ROOT / "training/configs/imitation_preview.yaml"))
    ap.add_argument("--seed", type=int, default=None,
                    help="override the file's seed (network, split, noise and rollout paths)")
    ap.add_argument("--rounds", type=int, default=None, help="DAgger rounds (dagger.rounds)")
    ap.add_argument("--run-dir", default=None, help="default training/runs/<name>_s<seed>")
    ap.add_argument("--expert-states", type=int, default=None, help="data.states")
    ap.add_argument("--dagger-states", type=int, default=None, help="dagger.states_per_round")
    ap.add_argument("--epochs", type=int, default=None, help="fit.epochs")
    return ap.parse_args(argv)


def _with_overrides(data: Any, args: argparse.Namespace) -> dict[str, Any]:
    """The file's mapping with the command line's overrides in their sections."""
    out = json.loads(json.dumps(data if isinstance(data, dict) else {}))
    if args.seed is not None:
        out["seed"] = args.seed
    for section, key, value in (("dagger", "rounds", args.rounds),
                                ("data", "states", args.expert_states),
                                ("dagger", "states_per_round", args.dagger_states),
                                ("fit", "epochs", args.epochs)):
        if value is not None:
            out.setdefault(section, {})[key] = value
    return out


def main(argv: Optional[list[str]] = None) -> int:
    args = _parse_args(argv)
    try:
        raw = read_yaml_file(args.config, MAX_CONFIG_BYTES)
        cfg = config_from_dict(_with_overrides(raw, args), str(args.config))
        check_heldout([Path(args.config)])
    except (ConfigError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 2
    run_dir = Path(args.run_dir) if args.run_dir else \
        REPO_ROOT / "training" / "runs" / f"{cfg.file.name}_s{cfg.file.seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    log_file = run_dir / "imitation.log"

    def log(text: str) -> None:
        print(text, flush=True)
        with open(log_file, "a") as f:
            f.write(text + "\n")

    summary = run_imitation(cfg, run_dir, log)
    print(json.dumps({"run_dir": str(run_dir), "best": summary["best"]}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
