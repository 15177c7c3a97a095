"""The held-out path suite of the honest benchmark (``python -m training.benchmark``).

Never used in training, PD tuning or snapshot selection: its paths come from the seeds in
:data:`HELDOUT_SEEDS`, disjoint from every seed those use (training ``seed``, validation
``ValidationConfig.seed`` and ``seed + 1``, the tuning search ``--seed``, the evaluation's
``RANDOM_EPISODES_SEED`` / ``TEST_PATHS_SEED``); ``tests/unit/test_benchmark.py`` asserts it over
every config file and run directory of the repository.

Kinds (lengths in L, NED, the ship starts at the origin heading north at u' = 1):

* ``sharp_corners``: 5 waypoints; first leg 8..12 L within +-20 deg of north, then turns of
  90..150 deg (random side) with legs 6..12 L.
* ``u_turns``: a lawnmower of two U-turns: legs 12..18 L joined by 4..7 L cross legs, every
  turn 90 deg to the same side then the other.
* ``gentle_curves``: 6 L straight, an arc of radius 20..40 L turning 90..180 deg, then the
  other way 45..120 deg (6 L chords; heading change 6 / R rad per waypoint).
* ``random``: ``training.evaluation.validation.random_paths`` (6 waypoints, legs 5..10 L, turns up to
  +-60 deg: the validation distribution) drawn from the held-out seed.
* ``paper``: the paper's ellipse and eight (``kcs_guidance`` scenarios ellipse_calm,
  eight_calm), which no training, tuning or selection step uses.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
import yaml

from kcs_guidance.paths import Scenario, load_scenario
from training.evaluation.validation import random_paths

#: kind -> seed of its numpy generator (documented, disjoint from training/selection/tuning)
HELDOUT_SEEDS: dict[str, int] = {"sharp_corners": 9_100_001, "u_turns": 9_100_002,
                                 "gentle_curves": 9_100_003, "random": 9_100_004}
#: kind -> number of paths
HELDOUT_COUNTS: dict[str, int] = {"sharp_corners": 6, "u_turns": 4, "gentle_curves": 4,
                                  "random": 8}
KINDS: tuple[str, ...] = ("sharp_corners", "u_turns", "gentle_curves", "random", "paper")
_REPO = Path(__file__).resolve().parents[2]


def _config_seeds(data: Any) -> set[int]:
    """Training seed, validation seed and validation seed + 1 of one config mapping."""
    from training.config import ValidationConfig
    data = data if isinstance(data, dict) else {}
    val = data.get("validation") if isinstance(data.get("validation"), dict) else {}
    vseed = int(val.get("seed", ValidationConfig.seed))
    return {int(data.get("seed", 0)), vseed, vseed + 1}


def seeds_in_use(config_files: Iterable[Path] = ()) -> dict[str, set[int]]:
    """Every seed that training, validation/selection, PD tuning and evaluation use.

    From the config files (``training/configs/*.yaml``, every ``training/runs/*/config.yaml``
    and ``config_files``) and the configs of the shipped policies (``kcs_drl_agent/models``,
    groups included): ``seed``, ``validation.seed`` and ``validation.seed + 1`` (the MDP
    success episodes of selection); the search seeds of the tuned PD files; the defaults of
    ``ValidationConfig``, ``tune_pd`` and ``evaluate``.
    """
    from training.config import ValidationConfig
    from training.evaluate import RANDOM_EPISODES_SEED, TEST_PATHS_SEED
    files = sorted((_REPO / "training" / "configs").glob("*.yaml")) + sorted(
        (_REPO / "training" / "runs").glob("*/config.yaml")) + list(config_files)
    train: set[int] = {0, ValidationConfig.seed, ValidationConfig.seed + 1}
    tuning: set[int] = {0}
    for f in files:
        data = yaml.safe_load(Path(f).read_text()) or {}
        if isinstance(data, dict) and "search" in data:     # pd_tuned.yaml, pd_frontier.yaml
            tuning.add(int(data["search"].get("seed", 0)))
            tuning |= _config_seeds({"validation": data["search"].get("validation", {})})
        else:
            train |= _config_seeds(data)
    for f in sorted((_REPO / "ros2_ws" / "src" / "kcs_drl_agent" / "models").rglob("*.json")):
        train |= _config_seeds(json.loads(f.read_text()).get("config"))
    return {"training_and_selection": train, "pd_tuning": tuning,
            "evaluation": {RANDOM_EPISODES_SEED, TEST_PATHS_SEED}}


def check_heldout(config_files: Iterable[Path] = ()) -> None:
    """Raise ValueError naming the seed and its use if a held-out seed is used elsewhere."""
    for use, seeds in seeds_in_use(config_files).items():
        shared = sorted(seeds & set(HELDOUT_SEEDS.values()))
        if shared:
            raise ValueError(f"held-out seed(s) {shared} also used by {use}: the benchmark "
                             "suite would not be held out")


def polyline_from_turns(heading0_rad: float, turns_rad: list[float], lengths_L: list[float]
                        ) -> np.ndarray:
    """Waypoints (M, 2) [L] from the origin: leg k has length lengths_L[k] and heading
    heading0 + sum(turns[:k]) (NED, clockwise from north); len(turns) = M - 1."""
    heading, p, out = heading0_rad, np.zeros(2), []
    for k, length in enumerate(lengths_L):
        if k > 0:
            heading += turns_rad[k - 1]
        p = p + length * np.array([math.cos(heading), math.sin(heading)])
        out.append(p.copy())
    return np.array(out)


def _sharp(rng: np.random.Generator) -> np.ndarray:
    h0 = math.radians(rng.uniform(-20.0, 20.0))
    turns = [math.radians(rng.uniform(90.0, 150.0)) * rng.choice((-1.0, 1.0)) for _ in range(4)]
    lengths = [rng.uniform(8.0, 12.0)] + [rng.uniform(6.0, 12.0) for _ in range(4)]
    return polyline_from_turns(h0, turns, lengths)


def _u_turn(rng: np.random.Generator) -> np.ndarray:
    h0 = math.radians(rng.uniform(-15.0, 15.0))
    side = float(rng.choice((-1.0, 1.0)))
    q = math.pi / 2
    turns = [side * q, side * q, -side * q, -side * q]
    lengths = [rng.uniform(12.0, 18.0), rng.uniform(4.0, 7.0), rng.uniform(12.0, 18.0),
               rng.uniform(4.0, 7.0), rng.uniform(12.0, 18.0)]
    return polyline_from_turns(h0, turns, lengths)


def _gentle(rng: np.random.Generator) -> np.ndarray:
    chord = 6.0
    h0 = math.radians(rng.uniform(-15.0, 15.0))
    side = float(rng.choice((-1.0, 1.0)))
    turns: list[float] = []
    for sign, lo, hi in ((side, 90.0, 180.0), (-side, 45.0, 120.0)):
        radius = rng.uniform(20.0, 40.0)
        n = max(1, int(round(math.radians(rng.uniform(lo, hi)) * radius / chord)))
        turns += [sign * chord / radius] * n
    return polyline_from_turns(h0, turns, [chord] * (len(turns) + 1))


_GENERATORS: dict[str, Callable[[np.random.Generator], np.ndarray]] = {
    "sharp_corners": _sharp, "u_turns": _u_turn, "gentle_curves": _gentle}


def heldout_suite() -> list[tuple[str, Scenario]]:
    """(kind, calm Scenario) for every path of the suite, in a fixed order."""
    out: list[tuple[str, Scenario]] = []
    for kind, gen in _GENERATORS.items():
        rng = np.random.default_rng(HELDOUT_SEEDS[kind])
        for j in range(HELDOUT_COUNTS[kind]):
            out.append((kind, Scenario(name=f"{kind}_{j}", waypoints_L=gen(rng),
                                       description=f"held-out {kind} {j} "
                                                   f"(seed {HELDOUT_SEEDS[kind]})")))
    rand = random_paths(HELDOUT_SEEDS["random"], HELDOUT_COUNTS["random"], 6, 5.0, 10.0, 60.0,
                        prefix="random")
    out += [("random", sc) for sc in rand]
    out += [("paper", load_scenario(name)) for name in ("ellipse_calm", "eight_calm")]
    return out
