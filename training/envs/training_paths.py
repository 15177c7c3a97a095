"""Training paths of the preview controllers: corners of any sharpness and arcs, mixed.

``EnvConfig.path_kind: mixed`` draws each episode's waypoints here (the ship starts at the
origin heading north). A path is a sequence of pieces until it has ``episode_waypoints``
waypoints (the last piece cut short):

* the first piece is a straight leg at a bearing U(-first_leg_max_bearing_deg, +..) from north
  (so the ship starts with a heading error);
* then, with probability 1 - ``arc_probability``, a corner: the heading turns by
  U(min_turn_deg, max_turn_deg) to a random side, then a leg U(segment_min_L, segment_max_L);
* or an arc tangent to the heading: radius R = U(arc_radius_L), turn theta = U(arc_turn_deg)
  to a random side, target chord c = U(arc_chord_L); n = floor(theta R / c) chords of
  2 R sin(theta / (2 n)), each turning theta / n (the first by half of it).

Every draw comes from the episode's generator, in the order written here. The ranges are
the config's; their defaults (``training/configs/*_preview.yaml``) are wider than the
held-out kinds, and no held-out seed or path is used.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def check_mixed(cfg: Any) -> None:
    """ValueError naming the field when the arcs of ``cfg`` (an EnvConfig) could give a chord
    shorter than its circle of acceptance or fewer than two chords."""
    for name in ("arc_radius_L", "arc_turn_deg", "arc_chord_L"):
        lo, hi = getattr(cfg, name)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise ValueError(f"{name} must be [lo, hi] with 0 < lo <= hi, got [{lo}, {hi}]")
    if not 0.0 <= cfg.arc_probability <= 1.0:
        raise ValueError(f"arc_probability must be in [0, 1], got {cfg.arc_probability}")
    if not 0.0 <= cfg.first_leg_max_bearing_deg <= 180.0:
        raise ValueError("first_leg_max_bearing_deg must be in [0, 180]")
    if math.radians(cfg.arc_turn_deg[0]) * cfg.arc_radius_L[0] < 2.0 * cfg.arc_chord_L[1]:
        raise ValueError("arc_radius_L: the shortest arc (arc_turn_deg lo x arc_radius_L lo) "
                         "must be at least twice the longest chord (arc_chord_L hi)")
    if 0.95 * cfg.arc_chord_L[0] <= cfg.switch_radius_L:
        raise ValueError("arc_chord_L: chords must be longer than switch_radius_L / 0.95")


def _arc(rng: np.random.Generator, p: np.ndarray, heading: float, cfg: Any
         ) -> tuple[list[np.ndarray], float]:
    """The waypoints of one arc from ``p`` at ``heading`` [rad]; (points, heading after)."""
    radius = rng.uniform(*cfg.arc_radius_L)
    side = float(rng.choice((-1.0, 1.0)))
    turn = math.radians(rng.uniform(*cfg.arc_turn_deg))
    chord_target = rng.uniform(*cfg.arc_chord_L)
    n = max(1, int(math.floor(turn * radius / chord_target)))
    step = turn / n
    chord = 2.0 * radius * math.sin(step / 2.0)
    h = heading + side * step / 2.0
    out = []
    for _ in range(n):
        p = p + chord * np.array([math.cos(h), math.sin(h)])
        out.append(p)
        h += side * step
    return out, heading + side * turn


def mixed_path(rng: np.random.Generator, cfg: Any) -> np.ndarray:
    """Waypoints (cfg.episode_waypoints, 2) [L, NED] of one mixed training path (module doc)
    from the origin; ``cfg``: an EnvConfig."""
    m = int(cfg.episode_waypoints)
    heading = math.radians(rng.uniform(-cfg.first_leg_max_bearing_deg,
                                       cfg.first_leg_max_bearing_deg))
    p = np.zeros(2)
    out: list[np.ndarray] = []
    while len(out) < m:
        if out and rng.uniform() < cfg.arc_probability:
            pts, heading = _arc(rng, p, heading, cfg)
            out += pts
        else:
            if out:
                heading += (math.radians(rng.uniform(cfg.min_turn_deg, cfg.max_turn_deg))
                            * float(rng.choice((-1.0, 1.0))))
            out.append(p + rng.uniform(cfg.segment_min_L, cfg.segment_max_L)
                       * np.array([math.cos(heading), math.sin(heading)]))
        p = out[-1]
    return np.array(out[:m]).reshape(m, 2)
