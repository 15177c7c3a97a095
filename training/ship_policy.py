"""Copy a run's selected policy into the agent package as the shipped weights.

    python -m training.ship_policy --run-dir training/runs/ddpg_paper_s0 [--which best]
        [--name ddpg_paper]

Copies ``<run-dir>/policy_<which>.safetensors`` and its JSON to
``ros2_ws/src/kcs_drl_agent/models/<name>.*`` (the JSON's ``weights_file`` and ``name``
updated, the weights and their sha256 untouched) and checks that the copy loads. Then run
``python -m training.evaluate --write-metadata`` to store the evaluation figures in the JSON.
"""

from __future__ import annotations

if __package__ in (None, ""):  # started as a file path: the modules import each other as a package
    import sys
    print("run this as a module from the repository root: python -m training.ship_policy", file=sys.stderr)
    sys.exit(2)

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Optional

from kcs_drl_agent.controller import DDPGController
from kcs_drl_agent.policy import load_policy

REPO_ROOT = Path(__file__).resolve().parents[1]
MODELS = REPO_ROOT / "ros2_ws" / "src" / "kcs_drl_agent" / "models"


def ship(src_json: Path, name: str, extra: Optional[dict] = None) -> Path:
    """Copy ``src_json`` (+ weights) to models/<name>.*; return the new JSON path."""
    load_policy(src_json)                       # refuse a bad source early
    meta = json.loads(src_json.read_text())
    MODELS.mkdir(parents=True, exist_ok=True)
    dst_w = MODELS / f"{name}.safetensors"
    shutil.copyfile(src_json.with_suffix(".safetensors"), dst_w)
    meta["weights_file"] = dst_w.name
    meta["name"] = name
    meta["shipped_from"] = str(src_json.relative_to(REPO_ROOT)
                               if src_json.is_relative_to(REPO_ROOT) else src_json)
    if extra:
        meta.update(extra)
    dst = MODELS / f"{name}.json"
    dst.write_text(json.dumps(meta, indent=2) + "\n")
    DDPGController.from_file(dst)
    return dst


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-dir", required=True)
    ap.add_argument("--which", default="best", help="best | final | a snapshot file stem")
    ap.add_argument("--name", default="ddpg_paper")
    args = ap.parse_args(argv)
    run = Path(args.run_dir).resolve()
    src = (run / f"policy_{args.which}.json") if args.which in ("best", "final") \
        else Path(args.which).with_suffix(".json")
    print(ship(src, args.name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
