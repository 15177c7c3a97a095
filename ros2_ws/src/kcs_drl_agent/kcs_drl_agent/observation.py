"""The DDPG agent's observation (paper eq. 4): the one builder for training and inference.

s_t = [d_c, chi_e, d_wp, r'] with
  d_c   cross-track error to the active segment [L]             (WaypointManager)
  chi_e course error, path bearing minus course over ground [rad] (WaypointManager)
  d_wp  distance to the active waypoint [L]                      (WaypointManager)
  r'    yaw rate, non-dimensional (r L / U_des)                  (state[R])

Each component is divided by its entry of ``ObservationSpec.scale`` before it goes to the
network (order-1 inputs); the paper's raw observation is ``scale = (1, 1, 1, 1)``.

Optional extra components (not in the paper; the "rich" agent variant), appended after the
four above in this order when named in ``ObservationSpec.names``:
  next_turn_rad  heading change at the active waypoint, ssa(pi_next - pi_p) [rad]; 0 on the
                 last segment

The environment (training/env.py, single and batched) and the controller
(kcs_drl_agent/controller.py, used by the ROS agent node) both call :func:`build_observation`;
the geometry comes from kcs_guidance's WaypointManager (one implementation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from kcs_guidance.waypoints import (BatchedWaypointManager, PathErrors, WaypointManager,
                                    course_over_ground_rad)
from kcs_sim.angles import ssa
from kcs_sim.model import PSI, R, STATE_SIZE, U, V, X, Y

OBSERVATION_NAMES: tuple[str, ...] = (
    "cross_track_error_L", "course_error_rad", "distance_to_waypoint_L", "yaw_rate_nd")
EXTRA_NAMES: tuple[str, ...] = ("next_turn_rad",)


@dataclass(frozen=True)
class ObservationSpec:
    """Observation definition: component names (fixed order) and the divisor of each."""

    scale: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    names: tuple[str, ...] = OBSERVATION_NAMES

    def __post_init__(self) -> None:
        object.__setattr__(self, "scale", tuple(float(s) for s in self.scale))
        object.__setattr__(self, "names", tuple(self.names))
        n0 = len(OBSERVATION_NAMES)
        if (self.names[:n0] != OBSERVATION_NAMES
                or self.names[n0:] != EXTRA_NAMES[:len(self.names) - n0]):
            raise ValueError(f"observation names must be {OBSERVATION_NAMES} optionally "
                             f"followed by {EXTRA_NAMES}, got {self.names}")
        if len(self.scale) != len(self.names) or not all(
                np.isfinite(s) and s > 0 for s in self.scale):
            raise ValueError(f"scale needs {len(self.names)} positive entries, got {self.scale}")

    @property
    def size(self) -> int:
        return len(self.names)

    @property
    def scale_array(self) -> np.ndarray:
        """The divisors as a float64 array (spec.size,)."""
        return np.asarray(self.scale, dtype=np.float64)

    @property
    def extras(self) -> tuple[str, ...]:
        """The optional components beyond the paper's four."""
        return self.names[len(OBSERVATION_NAMES):]

    def to_dict(self) -> dict[str, Any]:
        return {"names": list(self.names), "scale": list(self.scale),
                "definition": "obs[i] = raw[i] / scale[i]; raw = [d_c (L), chi_e (rad), "
                              "d_wp (L), r' (nd)] (paper eq. 4) + optional extras "
                              "[next_turn_rad (rad)], geometry from "
                              "kcs_guidance.waypoints.WaypointManager"}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "ObservationSpec":
        return cls(scale=tuple(d["scale"]), names=tuple(d["names"]))


def build_observation(cross_track_error_L, course_error_rad, distance_to_waypoint_L,
                      yaw_rate_nd, spec: ObservationSpec, *extras) -> np.ndarray:
    """Scaled observation, float32, shape (..., spec.size): scalars or (N,) arrays.

    ``extras``: the values of ``spec.extras`` in order (none for the paper's observation).
    """
    if len(extras) != len(spec.extras):
        raise ValueError(f"observation needs extras {spec.extras}, got {len(extras)} values")
    values = (cross_track_error_L, course_error_rad, distance_to_waypoint_L, yaw_rate_nd,
              *extras)
    if all(np.ndim(v) == 0 for v in values):          # one ship: skip the broadcasting
        return (np.array(values, dtype=np.float64) / spec.scale_array).astype(np.float32)
    raw = np.stack(np.broadcast_arrays(
        np.asarray(cross_track_error_L, dtype=np.float64),
        np.asarray(course_error_rad, dtype=np.float64),
        np.asarray(distance_to_waypoint_L, dtype=np.float64),
        np.asarray(yaw_rate_nd, dtype=np.float64),
        *(np.asarray(e, dtype=np.float64) for e in extras)), axis=-1)
    return (raw / spec.scale_array).astype(np.float32)


def next_turn_rad(manager: WaypointManager, err: PathErrors) -> float:
    """Heading change at the active waypoint to the next segment [rad]; 0 on the last one.

    Thin adapter: the next segment's direction from the manager's public waypoints, the same
    atan2(dy, dx) path-tangential angle the manager uses for ``path_angle_rad``.
    """
    k = err.active_index
    wp = manager.waypoints_L
    if k + 1 >= len(wp):
        return 0.0
    d = wp[k + 1] - wp[k]
    return float(ssa(math.atan2(d[1], d[0]) - err.path_angle_rad))


def observe(manager: WaypointManager, state_nd: np.ndarray, spec: ObservationSpec
            ) -> tuple[np.ndarray, PathErrors, float]:
    """Advance ``manager`` (switching rule) at the ship's position and build the observation.

    Returns (obs float32 (spec.size,), the manager's PathErrors, chi_e [rad]). Used by the training
    environment and by :class:`kcs_drl_agent.controller.DDPGController`. Raises ValueError for
    a state of the wrong shape or a non-finite position (WaypointManager).
    """
    s = np.asarray(state_nd, dtype=float)
    if s.shape != (STATE_SIZE,):
        raise ValueError(f"state_nd must have shape ({STATE_SIZE},), got {s.shape}")
    err = manager.update(float(s[X]), float(s[Y]))
    chi = course_over_ground_rad(float(s[PSI]), float(s[U]), float(s[V]))
    chi_e = manager.course_error_rad(chi, err.path_angle_rad)
    extras = [next_turn_rad(manager, err) for name in spec.extras if name == "next_turn_rad"]
    obs = build_observation(err.cross_track_error_L, chi_e, err.distance_to_waypoint_L,
                            s[R], spec, *extras)
    return obs, err, chi_e


def observe_batch(manager: BatchedWaypointManager, states_nd: np.ndarray, spec: ObservationSpec,
                  idx: Optional[np.ndarray] = None
                  ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """:func:`observe` for the ships ``idx`` (default all) of a :class:`BatchedWaypointManager`.

    ``states_nd`` (len(idx), STATE_SIZE). Returns (obs float32 (len(idx), spec.size), the
    manager's error arrays, chi_e (len(idx),) [rad]); the same formulas as :func:`observe`
    (chi = ssa(psi + atan2(v, u)), chi_e = ssa(chi - pi_p)), evaluated as arrays.
    """
    s = np.asarray(states_nd, dtype=float)
    if s.ndim != 2 or s.shape[1] != STATE_SIZE:
        raise ValueError(f"states_nd must have shape (n, {STATE_SIZE}), got {s.shape}")
    rows = np.arange(manager.n) if idx is None else np.asarray(idx, dtype=np.int64)
    err = manager.update(s[:, X], s[:, Y], rows)
    chi = ssa(s[:, PSI] + np.arctan2(s[:, V], s[:, U]))
    chi_e = ssa(chi - err["path_angle_rad"])
    extras = [manager.next_turn_rad(rows, err["active_index"])
              for name in spec.extras if name == "next_turn_rad"]
    obs = build_observation(err["cross_track_error_L"], chi_e, err["distance_to_waypoint_L"],
                            s[:, R], spec, *extras)
    return obs, err, chi_e
