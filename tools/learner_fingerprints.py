"""Bit fingerprints of the learners, to show that a rewrite of the update computes the same bits.

    python tools/learner_fingerprints.py --out /tmp/before.json      # at the old commit
    python tools/learner_fingerprints.py --out /tmp/after.json       # at the new one
    python tools/learner_fingerprints.py --compare /tmp/before.json /tmp/after.json

For DDPG, TD3 and SAC at K = 1 and 3 seeds: 1 200 updates on a fixed replay buffer, then one
exploring act; and a 20 000-step Trainer run of the shipped config. Records sha256 prefixes of
every seed's weights, targets and Adam moments (``seed_state``), of the actions, and the
logged statistics. About 15 s on 2 cores.

Bits depend on the torch build and the processor its kernels dispatch to, so compare two
files made on one machine with one torch only.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import torch

from training.learners.twin_critic import make_learner
from training.config import load_config
from training.learners.ddpg import DDPGConfig
from training.train import REPO_ROOT, Trainer


def _sha(t: torch.Tensor) -> str:
    return hashlib.sha256(t.contiguous().numpy().tobytes()).hexdigest()[:16]


def learner_case(algorithm: str, seeds: list[int], updates: int = 1200) -> dict:
    """One learner on a fixed random replay buffer: states after ``updates`` gradient steps."""
    lrn = make_learner(algorithm, 18, DDPGConfig(), seeds=seeds)
    g = torch.Generator().manual_seed(123)
    k, n = len(seeds), 3000
    for _ in range(3):
        lrn.buffer.add(torch.randn(k * n, 18, generator=g),
                       torch.rand(k * n, 1, generator=g) * 2 - 1,
                       torch.randn(k * n, generator=g), torch.randn(k * n, 18, generator=g),
                       (torch.rand(k * n, generator=g) < 0.05).float())
    stats = []
    for i in range(updates):
        lrn.gradient_step()
        if i % 400 == 399:
            stats.append(lrn.pop_stats())
    a, pre = lrn.act(torch.randn(k * 16, 18, generator=g), explore=True)
    return {"state": [_sha(lrn.seed_state(j)) for j in range(k)], "act": _sha(a),
            "pre": _sha(pre), "stats": stats}


def trainer_case(steps: int = 20_000) -> dict:
    """The shipped config's Trainer (environment, acting, replay, updates) for ``steps``."""
    cfg = load_config(REPO_ROOT / "training/configs/ddpg_paper.yaml")
    cfg.total_steps = steps
    cfg.validation.start_after_steps = 10 * steps + 1
    cfg.checkpoint_interval_steps = 0
    with tempfile.TemporaryDirectory() as d:
        tr = Trainer(cfg, Path(d), progress=False)
        rows = []
        while tr.env_steps < steps:
            tr.collect()
            tr.learn()
            if tr.env_steps % 4000 == 0:
                rows.append(tr.learner.pop_stats())
        return {"state": _sha(tr.learner.seed_state(0)), "stats": rows}


def fingerprints() -> dict:
    torch.set_num_threads(1)
    out = {}
    for algorithm in ("ddpg", "td3", "sac"):
        for seeds in ([0], [0, 1, 2]):
            out[f"{algorithm}/K{len(seeds)}"] = learner_case(algorithm, seeds)
    out["trainer"] = trainer_case()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--out", type=Path, help="write this machine's fingerprints here")
    group.add_argument("--compare", type=Path, nargs=2, metavar=("A", "B"))
    args = ap.parse_args(argv)
    if args.out:
        args.out.write_text(json.dumps(fingerprints(), indent=1))
        print(f"wrote {args.out}")
        return 0
    a, b = (json.loads(p.read_text()) for p in args.compare)
    differ = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    print(f"{len(set(a) | set(b)) - len(differ)} of {len(set(a) | set(b))} fingerprints equal"
          + (f"; differ: {', '.join(differ)}" if differ else ""))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
