"""Copy a run's selected policy into the agent package as a shipped, self-describing policy.

    python -m training.ship_policy --run-dir training/runs/ddpg_paper_s0 [--which best]
        [--name ddpg_paper]
    python -m training.ship_policy --group --run-dir training/runs/td3_paper_s0 \\
        training/runs/td3_paper_s1 ...

Copies ``<run-dir>/policy_<which>.safetensors`` and its JSON to
``ros2_ws/src/kcs_drl_agent/models/<name>.*`` (``--group``: to ``models/groups/<run folder
name>.*``, the learned groups of ``python -m training.benchmark``), the weights and their
sha256 untouched. The JSON (which holds the config and the seed) gets ``name``,
``weights_file``, ``shipped_from``, ``log_summary`` (the run's ``summary.json`` and its
validation rows from ``log.csv``) and ``validation_evaluation`` (the policy run again on the
validation paths and MDP episodes of its config: the figures selection ranks). The copy is
checked to load. For the two policies the agent loads by name, run ``python -m
training.evaluate --write-metadata`` afterwards to store the paper's cases (``evaluation``).
Training runs stay in training/runs/ (ignored by git); only shipped policies are committed.
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.ship_policy", file=sys.stderr)
    sys.exit(2)

import argparse
import csv
import json
import shutil
import sys
from pathlib import Path
from typing import Any, Optional

from kcs_common.config_io import read_yaml_file
from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.policy import PolicyLoadError, load_policy
from training.config import (MAX_CONFIG_BYTES, ConfigError, TrainConfig,
                             config_from_dict)

REPO_ROOT = Path(__file__).resolve().parents[1]
MODELS = REPO_ROOT / "ros2_ws" / "src" / "kcs_drl_agent" / "models"
GROUPS = MODELS / "groups"
#: the config sections a policy's validation needs (the learner's may hold older keys)
_VALIDATION_SECTIONS = ("env", "validation", "controller")
_VAL_COLUMNS = ("env_steps", "val_success", "val_all_completed", "val_rms_cte_L",
                "val_mean_abs_rudder_deg")


def log_summary(run_dir: Path) -> dict[str, Any]:
    """The run's ``summary.json`` and the validation rows of its ``log.csv`` (numbers as
    read); an absent file is left out."""
    out: dict[str, Any] = {}
    summary = run_dir / "summary.json"
    if summary.is_file():
        out["summary"] = json.loads(summary.read_text())
    log = run_dir / "log.csv"
    if log.is_file():
        with open(log, newline="") as f:
            rows = [r for r in csv.DictReader(f) if r.get("val_rms_cte_L")]
        out["validations"] = [{k: float(r[k]) for k in _VAL_COLUMNS} for r in rows]
    return out


def validation_config(meta: dict[str, Any]) -> TrainConfig:
    """The env, validation and controller sections of a policy's config."""
    cfg = meta.get("config") or {}
    return config_from_dict({k: cfg[k] for k in _VALIDATION_SECTIONS if k in cfg},
                            "policy config")


def ship(src_json: Path, name: str, extra: Optional[dict] = None,
         dest_dir: Path = MODELS) -> Path:
    """Copy ``src_json`` (+ weights) to ``dest_dir/<name>.*`` with its log summary and
    validation evaluation; return the new JSON path."""
    from training.train import validation_figures     # the trainer's own selection figures
    load_policy(src_json)                       # refuse a bad source early
    meta = json.loads(src_json.read_text())
    proto = DDPGController.from_file(src_json)
    meta["validation_evaluation"] = validation_figures(proto.actor, validation_config(meta))
    meta["log_summary"] = log_summary(src_json.parent)
    dest_dir.mkdir(parents=True, exist_ok=True)
    dst_w = dest_dir / f"{name}.safetensors"
    shutil.copyfile(src_json.with_suffix(".safetensors"), dst_w)
    meta["weights_file"] = dst_w.name
    meta["name"] = name
    meta["shipped_from"] = str(src_json.relative_to(REPO_ROOT)
                               if src_json.is_relative_to(REPO_ROOT) else src_json)
    if extra:
        meta.update(extra)
    dst = dest_dir / f"{name}.json"
    dst.write_text(json.dumps(meta, indent=2) + "\n")
    DDPGController.from_file(dst)
    return dst


def candidates(run: Path) -> list[tuple[Path, dict[str, Any]]]:
    """(policy file, its validation figures) of every validated policy of a run folder: a
    trainer's ``snapshots/step_<n>``, an imitation's ``policy_round<i>``; the figures are the
    ones each file's JSON recorded when it was written (``training.validation``)."""
    out = []
    for p in sorted(run.glob("snapshots/step_*.json")) + sorted(run.glob("policy_round*.json")):
        figures = (json.loads(p.read_text()).get("training") or {}).get("validation")
        if figures:
            out.append((p, figures))
    return out


def select(run: Path | list[Path], rule_config: Optional[Path] = None
           ) -> tuple[Path, dict[str, Any]]:
    """The policy of ``run`` (or of several runs: the best of all) that the selection rule of
    ``rule_config``'s ``validation`` section (default the first run's own ``config.yaml``)
    ranks first among those that qualify (MDP success >= ``min_success``), from the figures
    the runs recorded; and what was done. The rule can change after a run (a better rule,
    fixed before any held-out run) without training again. ValueError when no candidate
    qualifies."""
    from training.config import load_config
    from training.evaluation.validation import selection_key
    runs = [run] if isinstance(run, Path) else list(run)
    run = runs[0]
    src = rule_config or run / "config.yaml"
    if rule_config:
        v = load_config(src).validation
    else:
        own = read_yaml_file(src, MAX_CONFIG_BYTES) if src.is_file() else None
        if not isinstance(own, dict) or "validation" not in own:
            raise ValueError(f"{src}: no validation section to rank by; name the training "
                             "config with --rule-config")
        v = validation_config({"config": own}).validation
    found = [c for r in runs for c in candidates(r)]
    ok = [(p, f) for p, f in found if f["success_rate"] >= v.min_success]
    if not ok:
        raise ValueError(f"{run}: none of {len(found)} validated policies reaches "
                         f"min_success {v.min_success}")
    key = (lambda pf: selection_key(pf[1], v.selection_rule,
                                    v.selection_rudder_weight_L_per_deg))
    best, figures = min(ok, key=key)
    return best, {"rule": v.selection_rule, "rule_config": str(src),
                  "runs": [r.name for r in runs], "candidates": len(found),
                  "qualified": len(ok), "selected": f"{best.parent.name}/{best.stem}"
                  if len(runs) > 1 else best.stem, "figures": figures}


def _source(run: Path, which: str, rule_config: Optional[Path]
            ) -> tuple[Path, Optional[dict[str, Any]]]:
    if which == "selected":
        return select(run, rule_config)
    return ((run / f"policy_{which}.json") if which in ("best", "final")
            else Path(which).with_suffix(".json")), None


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-dir", required=True, nargs="+",
                    help="the run folder (several with --group, or with --which selected: "
                         "the best of all of them)")
    ap.add_argument("--which", default="best",
                    help="best | final | selected (ranked again from the run's recorded "
                         "validations under --rule-config's rule) | a snapshot file stem")
    ap.add_argument("--rule-config", default=None,
                    help="with --which selected: the training config whose validation "
                         "section ranks (default the run's own config.yaml)")
    ap.add_argument("--name", default="ddpg_paper")
    ap.add_argument("--group", action="store_true",
                    help="ship into models/groups/ under each run folder's name")
    args = ap.parse_args(argv)
    if len(args.run_dir) > 1 and not args.group and args.which != "selected":
        print("ship_policy: --run-dir: one run folder (several only with --group, or with "
              "--which selected: the best of them)", file=sys.stderr)
        return 2
    try:
        if not args.group and len(args.run_dir) > 1:       # --which selected over all runs
            src, selection = select([Path(r).resolve() for r in args.run_dir],
                                    Path(args.rule_config) if args.rule_config else None)
            print(ship(src, args.name, extra={"selection": selection}, dest_dir=MODELS))
            return 0
        for run in (Path(r).resolve() for r in args.run_dir):
            name, dest = (run.name, GROUPS) if args.group else (args.name, MODELS)
            src, selection = _source(run, args.which,
                                     Path(args.rule_config) if args.rule_config else None)
            extra = {"selection": selection} if selection else None
            print(ship(src, name, extra=extra, dest_dir=dest))
    except (PolicyLoadError, ConfigError, OSError, ValueError) as exc:
        print(f"ship_policy: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
