"""Sweeps: a grid or list of training configs x seeds, run as Ray Tune trials.

    python -m training.sweep training/sweeps/three_seeds.yaml [--out DIR] [--address ADDR]
        [--num-cpus N] [--aggregate-only]

The sweep file (YAML; every key checked before any trial starts, an error names the file
and the field)::

    name: three_seeds                       # output: training/runs/sweeps/<name>/ (or --out)
    base: training/configs/ddpg_paper.yaml  # the config every trial starts from
    seeds: [0, 1, 2]                        # every config runs every seed
    seeds_per_trial: 1                      # > 1: a trial trains that many seeds at once
    total_steps: 1280000                    # optional: overrides the base's
    set: {validation.n_paths: 8}            # optional: dotted keys set in every config
    configs:                                # optional list (default: the base alone)
      - name: paper
        set: {}
      - name: no_cte_penalty
        set: {env.cross_track_penalty: 0.0}
    grid:                                   # optional: the cartesian product, x configs
      controller.switch_radius_L: [1.5, 2.0]

Each trial is one config and ``seeds_per_trial`` seeds on one core (Ray resource
``{"cpu": 1}``), and writes the same run folder as ``python -m training.train`` for each of
its seeds: ``<out>/trials/<config>_s<seed>/`` (config.yaml, log.csv, train.log, policy_best,
policy_final, summary.json, returns_loss.png; the git commit is in the policy metadata).
Resumable: run the same command again after an interruption; finished seeds are read back
from their ``summary.json``, interrupted ones continue from their ``checkpoint.pt`` (every
``checkpoint_interval_steps``) or start again, and Tune restores its experiment state from
``<out>/ray``. A trial that fails (NaN stop, lock stop, an exception) is reported in the table
with its reason; the other trials go on. Results: ``<out>/sweep.json``, ``<out>/sweep.md``
(mean, spread and every seed of each config) and ``<out>/sweep.png``.

Ray: by default an embedded local Ray (``ray.init`` with this machine's cores, no dashboard,
every service on 127.0.0.1, usage statistics off, trials at the priority of the command that
started them: ``RAY_worker_niceness=0`` unless it is set, not Ray's default, which adds 15). On a
cluster: ``ray start --head
--node-ip-address=<head ip>`` on the head, ``ray start --address=<head ip>:6379`` on each
worker, then ``python -m training.sweep FILE --address <head ip>:6379 --out
/shared/storage/<name>``; ``--out`` must be storage every node sees (NFS or similar): the run
folders and Tune's state are written there.
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.sweep", file=sys.stderr)
    sys.exit(2)

import argparse
import copy
import dataclasses
import itertools
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Optional

from kcs_common.config_io import ConfigError, read_yaml_file, validate
from training.config import config_from_dict, load_config

REPO_ROOT = Path(__file__).resolve().parents[1]
MAX_SWEEP_FILE_BYTES = 256 * 1024
SweepError = ConfigError          #: a sweep file that cannot be run (file, field, problem)


@dataclasses.dataclass
class TrialSpec:
    """One trial: a config (resolved dict) and the seeds it trains."""

    config_name: str
    config: dict[str, Any]
    seeds: list[int]

    @property
    def trial_id(self) -> str:
        return f"{self.config_name}_s{'-'.join(str(s) for s in self.seeds)}"


@dataclasses.dataclass
class Sweep:
    """A checked sweep file: its name, source and the trials it expands to."""

    name: str
    source: str
    seeds: list[int]
    trials: list[TrialSpec]
    config_names: list[str]


# -- the sweep file --------------------------------------------------------------------------
def _file_model():
    """The pydantic model of a sweep file (strict: a seed must be an integer, not text)."""
    from typing import Annotated, List
    from pydantic import BaseModel, ConfigDict, Field

    class ConfigEntry(BaseModel):
        model_config = ConfigDict(extra="forbid", strict=True)
        name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$")]
        set: dict[str, Any] = {}

    class SweepFile(BaseModel):
        model_config = ConfigDict(extra="forbid", strict=True)
        name: Optional[Annotated[str, Field(min_length=1)]] = None
        base: str
        seeds: Annotated[List[int], Field(min_length=1)]
        seeds_per_trial: Annotated[int, Field(ge=1)] = 1
        total_steps: Optional[int] = None
        set: dict[str, Any] = {}
        configs: Annotated[List[ConfigEntry], Field(min_length=1)] = [ConfigEntry(name="base")]
        grid: Optional[Annotated[dict[str, Annotated[List[Any], Field(min_length=1)]],
                                 Field(min_length=1)]] = None

    return SweepFile


def _read(path: Path):
    """The checked sweep file (``kcs_common.config_io``: size limit, no key twice, pydantic)."""
    spec = validate(_file_model(), read_yaml_file(path, MAX_SWEEP_FILE_BYTES), str(path))
    if len(set(spec.seeds)) != len(spec.seeds):
        raise ConfigError(str(path), "seeds", f"repeated values {spec.seeds}")
    return spec


def _configs(src: str, spec) -> list[tuple[str, dict[str, Any]]]:
    """The named settings of ``configs`` x ``grid`` (each a dict of dotted keys)."""
    out = [(c.name, dict(c.set)) for c in spec.configs]
    if spec.grid is not None:
        grid = spec.grid
        combos = []
        for name, setting in out:
            for values in itertools.product(*grid.values()):
                label = "_".join(f"{k.split('.')[-1]}={v}" for k, v in zip(grid, values))
                combos.append((f"{name}__{label}", {**setting, **dict(zip(grid, values))}))
        out = combos
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ConfigError(src, "configs", f"names must be unique, got {names}")
    return out


def _apply(config: dict[str, Any], dotted: dict[str, Any], src: str, field: str
           ) -> dict[str, Any]:
    """``config`` with the dotted keys set; an unknown key is refused naming it."""
    out = copy.deepcopy(config)
    for key, value in dotted.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                raise ConfigError(src, f"{field}.{key}", f"'{p}' is not a config section")
            node = node[p]
        if parts[-1] not in node:
            raise ConfigError(src, f"{field}.{key}", "unknown config key")
        node[parts[-1]] = value
    return out


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; every config is built (and so validated) here.
    Raises ``ConfigError`` (``file: field 'x': problem``)."""
    p = Path(path)
    src = str(p)
    spec = _read(p)
    base_file = REPO_ROOT / spec.base if not Path(spec.base).is_absolute() else Path(spec.base)
    try:
        base = load_config(base_file).to_dict()
    except ConfigError as exc:
        raise ConfigError(src, "base", str(exc)) from None
    if spec.total_steps is not None:
        base = _apply(base, {"total_steps": spec.total_steps}, src, "total_steps")
    base = _apply(base, spec.set, src, "set")
    trials, names = [], []
    for cname, setting in _configs(src, spec):
        cfg = _apply(base, setting, src, f"configs[{cname}].set")
        cfg["name"] = cname
        config_from_dict(cfg, f"{src}: config {cname}")
        names.append(cname)
        for j in range(0, len(spec.seeds), spec.seeds_per_trial):
            trials.append(TrialSpec(cname, cfg, spec.seeds[j:j + spec.seeds_per_trial]))
    return Sweep(name=spec.name or p.stem, source=src, seeds=list(spec.seeds), trials=trials,
                 config_names=names)


# -- one trial (runs inside a Ray worker) ----------------------------------------------------
def seed_dir(out_dir: Path, config_name: str, seed: int) -> Path:
    return Path(out_dir) / "trials" / f"{config_name}_s{seed}"


def _done(run_dir: Path) -> Optional[dict[str, Any]]:
    f = run_dir / "summary.json"
    return json.loads(f.read_text()) if f.is_file() else None


def run_trial(params: dict[str, Any]) -> dict[str, Any]:
    """Train one trial's seeds into their run folders (or read them back when finished)."""
    from training.config import config_from_dict as build
    from training.train import Trainer, write_run_config

    spec = TrialSpec(params["config_name"], params["config"], list(params["seeds"]))
    out = Path(params["out_dir"])
    dirs = [seed_dir(out, spec.config_name, s) for s in spec.seeds]
    summaries = [_done(d) for d in dirs]
    if any(s is None for s in summaries):
        cfg = build(spec.config, spec.config_name)
        cfg.seed = spec.seeds[0]
        for s, d in zip(spec.seeds, dirs):
            write_run_config(dataclasses.replace(cfg, seed=s), d)
        trainer = Trainer(cfg, dirs[0], progress=False, seeds=spec.seeds, run_dirs=dirs)
        if trainer.checkpoint_path.is_file():
            trainer.load_checkpoint()
        trainer.run()
        summaries = trainer.summaries
    metrics = {"status": "completed", "reason": ""}
    failed = [s for s in summaries if s["status"] != "completed"]
    if failed:
        metrics = {"status": "failed", "reason": "; ".join(
            f"seed {s['seed']}: {s['status']}" for s in failed)}
    return {**metrics, "wall_s": max(s["wall_s"] for s in summaries),
            "seeds": ",".join(str(s) for s in spec.seeds)}


def _tune_trial(config: dict[str, Any]) -> None:
    """The Tune function trainable: one trial, one final report."""
    from ray import tune
    tune.report(run_trial(config["params"]))


# -- Ray ---------------------------------------------------------------------------------------
def _loopback_env() -> None:
    """Environment of the embedded Ray, set before ``ray`` is first imported (Ray reads it at
    import time) and inherited by every Ray process.

    Ray on Linux replaces a loopback node address by the machine's public one, and its gRPC
    servers then listen on every interface. RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 turns off
    Ray's multi-node support for this process tree (``ray_constants.ENABLE_RAY_CLUSTER``, the
    switch Ray uses on macOS and Windows), so the node address stays 127.0.0.1 and every
    service (GCS, raylet, workers, runtime-env agent) listens on 127.0.0.1 only
    (tests/unit/test_sweep.py checks the listening sockets: if a Ray release drops the switch, the
    test fails rather than the sweep silently listening on the network).

    Ray raises the niceness of its workers, which run the trials, by 15 (``worker_niceness``,
    an increment: ``nice(15)``), so that its own services stay responsive beside them. On a
    machine whose cores are all busy that starves the trials: a nice-15 process gets about
    1/30 of a core against a nice-0 one (the kernel's weights 36 and 1024), and a tiny 4-trial
    sweep took 386 s with both cores busy against 31 s quiet. Here the trials are the job, so
    they keep the sweep command's own niceness, as ``python -m training.train`` would; a
    ``RAY_worker_niceness`` already set wins.
    """
    if "ray" in sys.modules:
        raise RuntimeError("ray was imported before the sweep set its environment")
    os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    os.environ.setdefault("RAY_worker_niceness", "0")


def start_ray(address: Optional[str], num_cpus: Optional[int]) -> None:
    """Embedded local Ray on 127.0.0.1 (no dashboard, no usage statistics), or a cluster."""
    if address:
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    else:
        _loopback_env()
    import ray
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(REPO_ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
    if address:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
        return
    ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False,
             _node_ip_address="127.0.0.1", log_to_driver=False, configure_logging=False)


def _tuner(sweep: Sweep, out_dir: Path):
    """A new Tuner over the trials, or the interrupted experiment of a previous run."""
    from ray import tune
    trainable = tune.with_resources(_tune_trial, {"cpu": 1})
    exp = out_dir / "ray" / sweep.name
    if tune.Tuner.can_restore(str(exp)):
        return tune.Tuner.restore(str(exp), trainable, resume_unfinished=True,
                                  resume_errored=False)
    space = {"params": tune.grid_search([
        {"config_name": t.config_name, "config": t.config, "seeds": t.seeds,
         "out_dir": str(out_dir)} for t in sweep.trials])}
    return tune.Tuner(trainable, param_space=space,
                      run_config=tune.RunConfig(
                          name=sweep.name, storage_path=str(out_dir / "ray"),
                          failure_config=tune.FailureConfig(fail_fast=False), verbose=0))


def run_sweep(sweep: Sweep, out_dir: Path, address: Optional[str] = None,
              num_cpus: Optional[int] = None) -> dict[str, Any]:
    """All trials through Ray Tune (restoring an interrupted experiment), then the table."""
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    start_ray(address, num_cpus)
    import ray
    errors: dict[str, str] = {}
    try:
        for r in _tuner(sweep, out_dir).fit():
            if r.error is not None:
                p = (r.config or {}).get("params", {})
                tid = TrialSpec(p.get("config_name", "?"), {}, list(p.get("seeds", []))).trial_id
                lines = str(r.error).strip().splitlines() or [""]
                errors[tid] = f"{type(r.error).__name__}: {lines[-1][:300]}"
    finally:
        ray.shutdown()
    return aggregate(sweep, out_dir, errors, time.perf_counter() - t0)


# -- the table ---------------------------------------------------------------------------------
_METRICS = ("return_mean100", "success_rate100", "best_rms_cte_L", "best_success",
            "best_mean_abs_rudder_deg", "wall_s")


def _seed_row(sweep: Sweep, out_dir: Path, t: TrialSpec, seed: int,
              errors: dict[str, str]) -> dict[str, Any]:
    s = _done(seed_dir(out_dir, t.config_name, seed))
    row: dict[str, Any] = {"config": t.config_name, "seed": seed, "trial": t.trial_id}
    if s is None:
        row.update(status="failed", reason=errors.get(t.trial_id, "did not finish"))
        return row
    last, best = s.get("last_row") or {}, s.get("best") or {}
    last = {k: _finite(v) for k, v in last.items()}
    row.update(status="completed" if s["status"] == "completed" else "failed",
               reason="" if s["status"] == "completed" else s["status"],
               wall_s=s["wall_s"], env_steps=s["env_steps"],
               return_mean100=last.get("return_mean100"),
               success_rate100=last.get("success_rate100"),
               best_rms_cte_L=best.get("rms_cte_L"), best_success=best.get("success_rate"),
               best_mean_abs_rudder_deg=best.get("mean_abs_rudder_deg"),
               best_env_steps=best.get("env_steps"))
    return row


def _finite(v: Any) -> Any:
    """None for NaN/inf (JSON has no NaN; "-" in the table)."""
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _stats(values: list[float]) -> Optional[dict[str, float]]:
    v = [x for x in values if isinstance(x, (int, float)) and math.isfinite(x)]
    if not v:
        return None
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return {"mean": m, "std": sd, "min": min(v), "max": max(v), "n": len(v)}


def aggregate(sweep: Sweep, out_dir: Path, errors: dict[str, str],
              wall_s: Optional[float] = None) -> dict[str, Any]:
    """sweep.json, sweep.md and sweep.png from the trials' run folders."""
    rows = [_seed_row(sweep, out_dir, t, s, errors) for t in sweep.trials for s in t.seeds]
    configs = {}
    for name in sweep.config_names:
        mine = [r for r in rows if r["config"] == name and r["status"] == "completed"]
        configs[name] = {m: _stats([r.get(m) for r in mine]) for m in _METRICS}
        configs[name]["completed"] = f"{len(mine)}/{sum(r['config'] == name for r in rows)}"
    result = {"sweep": sweep.name, "source": sweep.source, "wall_s": wall_s,
              "configs": configs, "seeds": rows}
    (out_dir / "sweep.json").write_text(json.dumps(result, indent=2) + "\n")
    (out_dir / "sweep.md").write_text(_markdown(result))
    try:
        _plot(result, out_dir / "sweep.png")
    except Exception as exc:  # the table matters more than the figure
        print(f"sweep plot failed: {exc}", file=sys.stderr)
    return result


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "-"
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def _markdown(res: dict[str, Any]) -> str:
    lines = [f"# Sweep {res['sweep']}", "", f"From `{res['source']}`"
             + (f", {res['wall_s']:.0f} s wall" if res.get("wall_s") else "") + ".", "",
             "| config | completed | " + " | ".join(f"{m} mean (std) [min, max]"
                                                   for m in _METRICS) + " |",
             "|---|---|" + "---|" * len(_METRICS)]
    for name, c in res["configs"].items():
        cells = []
        for m in _METRICS:
            st = c[m]
            cells.append("-" if st is None else f"{st['mean']:.3f} ({st['std']:.3f}) "
                                                f"[{st['min']:.3f}, {st['max']:.3f}]")
        lines.append(f"| {name} | {c['completed']} | " + " | ".join(cells) + " |")
    lines += ["", "Every seed:", "",
              "| config | seed | status | reason | " + " | ".join(_METRICS) + " |",
              "|---|---|---|---|" + "---|" * len(_METRICS)]
    for r in res["seeds"]:
        lines.append(f"| {r['config']} | {r['seed']} | {r['status']} | {r.get('reason', '')} | "
                     + " | ".join(_fmt(r.get(m)) for m in _METRICS) + " |")
    return "\n".join(lines) + "\n"


def _plot(res: dict[str, Any], png: Path) -> None:
    """Per config: every seed's final mean return (and selected RMS error) and the mean."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(res["configs"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, m, label in ((axes[0], "return_mean100", "mean return, last 100 episodes"),
                         (axes[1], "best_rms_cte_L", "selected snapshot: RMS cte [L]")):
        for i, name in enumerate(names):
            ys = [r.get(m) for r in res["seeds"] if r["config"] == name
                  and r["status"] == "completed" and r.get(m) is not None]
            ax.plot([i] * len(ys), ys, "o", color="C0", alpha=0.7)
            if ys:
                ax.plot([i - 0.2, i + 0.2], [sum(ys) / len(ys)] * 2, color="C3")
        ax.set_xticks(range(len(names)), names, rotation=20, ha="right")
        ax.set_ylabel(label)
    fig.suptitle(f"sweep {res['sweep']}: every seed (dots), mean (bar)")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep_file")
    ap.add_argument("--out", default=None, help="default training/runs/sweeps/<name>")
    ap.add_argument("--address", default=None,
                    help="a running Ray cluster (head host:port); default: embedded local Ray")
    ap.add_argument("--num-cpus", type=int, default=None,
                    help="embedded Ray: cores to use (default: all of this machine's)")
    ap.add_argument("--aggregate-only", action="store_true",
                    help="only rebuild sweep.json/md/png from the run folders")
    args = ap.parse_args(argv)
    try:
        sweep = load_sweep(args.sweep_file)
    except SweepError as exc:
        print(f"sweep refused: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else REPO_ROOT / "training" / "runs" / "sweeps" / sweep.name
    if args.aggregate_only:
        res = aggregate(sweep, out.resolve(), {})
    else:
        res = run_sweep(sweep, out, args.address, args.num_cpus)
    print((out / "sweep.md").read_text())
    return 0 if all(r["status"] == "completed" for r in res["seeds"]) else 1


if __name__ == "__main__":
    sys.exit(main())
