"""The DDPG agent's observation (paper eq. 4): the one builder for training and inference.

s_t = [d_c, chi_e, d_wp, r'] with
  d_c   cross-track error to the active segment [L]             (WaypointManager)
  chi_e course error, course over ground minus path bearing, ssa(chi - pi_p) [rad] (WaypointManager)
  d_wp  distance to the active waypoint [L]                      (WaypointManager)
  r'    yaw rate, non-dimensional (r L / U_des)                  (state[R])

Each component is divided by its entry of ``ObservationSpec.scale`` before it goes to the
network (order-1 inputs); the paper's raw observation is ``scale = (1, 1, 1, 1)``.

Optional extra components (not in the paper; options of the config, not code forks),
appended after the four above in the order of ``EXTRA_NAMES`` when named in
``ObservationSpec.names`` (any subset; an unknown name is refused naming the field):
  next_turn_rad          heading change at the active waypoint, ssa(pi_next - pi_p) [rad]; 0 on
                         the last segment (anticipation; the distance to the next segment's start
                         is the paper's d_wp)
  next_segment_length_L  length of the segment after the active waypoint [L]; 0 on the last one
  rudder_angle_rad       actual rudder angle delta (state[DELTA]) [rad]
  relative_wind_u_nd,    the wind as measured onboard: ship velocity relative to the air in the
  relative_wind_v_nd     body frame, (u_rw, v_rw) of kcs_sim.model (= (u, v) minus the air
                         velocity relative to the water, rotated into the body frame) [U_des]
  current_u_nd,          the ocean current (where known) in the body frame [U_des]; a placeholder
  current_v_nd           input that is zero until a current is given (``Disturbance``)
The disturbance comes from a :class:`Disturbance` (wind and current as kcs_sim.model.step_nd
takes them); none given = calm water, no current.

The environment (training/envs/paper_mdp.py, single and batched) and the controller
(kcs_drl_agent/controller.py, used by the ROS agent node) both call :func:`build_observation`;
the geometry comes from kcs_guidance's WaypointManager (one implementation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np

from kcs_guidance.waypoints import (BatchedWaypointManager, PathErrors, WaypointManager,
                                    course_over_ground_rad)
from kcs_common.angles import ssa
from kcs_sim.model import DELTA, PSI, R, STATE_SIZE, U, V, X, Y
from kcs_common.state import check_state_nd

OBSERVATION_NAMES: tuple[str, ...] = (
    "cross_track_error_L", "course_error_rad", "distance_to_waypoint_L", "yaw_rate_nd")
EXTRA_NAMES: tuple[str, ...] = (
    "next_turn_rad", "next_segment_length_L", "rudder_angle_rad", "relative_wind_u_nd",
    "relative_wind_v_nd", "current_u_nd", "current_v_nd")


@dataclass(frozen=True)
class Disturbance:
    """Wind and current as ``kcs_sim.model.step_nd`` takes them: speeds / U_des, directions the
    air / water moves TO [rad, NED]."""

    wind_speed_nd: float = 0.0
    wind_to_rad: float = 0.0
    current_speed_nd: float = 0.0
    current_to_rad: float = 0.0


CALM = Disturbance()


@dataclass(frozen=True)
class ObservationSpec:
    """Observation definition: component names (fixed order) and the divisor of each."""

    scale: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    names: tuple[str, ...] = OBSERVATION_NAMES

    def __post_init__(self) -> None:
        object.__setattr__(self, "scale", tuple(float(s) for s in self.scale))
        object.__setattr__(self, "names", tuple(self.names))
        n0 = len(OBSERVATION_NAMES)
        unknown = [n for n in self.names if n not in OBSERVATION_NAMES + EXTRA_NAMES]
        if unknown:
            raise ValueError(f"observation names: unknown component(s) {unknown}; known: "
                             f"{list(OBSERVATION_NAMES + EXTRA_NAMES)}")
        extras = self.names[n0:]
        if (self.names[:n0] != OBSERVATION_NAMES
                or list(extras) != sorted(set(extras), key=EXTRA_NAMES.index)):
            raise ValueError(f"observation names must be {OBSERVATION_NAMES} followed by any of "
                             f"{EXTRA_NAMES} once each in that order, got {self.names}")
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
                              "(kcs_drl_agent.observation.EXTRA_NAMES, units in the names), "
                              "geometry from kcs_guidance.waypoints.WaypointManager"}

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


def next_segment_length_L(manager: WaypointManager, err: PathErrors) -> float:
    """Length of the segment after the active waypoint [L]; 0 on the last one."""
    k = err.active_index
    wp = manager.waypoints_L
    return 0.0 if k + 1 >= len(wp) else float(np.hypot(*(wp[k + 1] - wp[k])))


def onboard_disturbance(state_nd: np.ndarray, d: Disturbance) -> tuple[float, float, float, float]:
    """(u_rw, v_rw, u_c, v_c) [U_des], body frame: the ship's velocity relative to the air as
    in kcs_sim.model's wind loads, and the current velocity."""
    psi = float(state_nd[PSI])
    cp, sp = math.cos(psi), math.sin(psi)
    cn, ce = d.current_speed_nd * math.cos(d.current_to_rad), \
        d.current_speed_nd * math.sin(d.current_to_rad)
    an = d.wind_speed_nd * math.cos(d.wind_to_rad) - cn     # air relative to the water, NED
    ae = d.wind_speed_nd * math.sin(d.wind_to_rad) - ce
    u_rw = float(state_nd[U]) - (an * cp + ae * sp)
    v_rw = float(state_nd[V]) - (ae * cp - an * sp)
    return u_rw, v_rw, cn * cp + ce * sp, ce * cp - cn * sp


def extra_values(spec: ObservationSpec, manager: WaypointManager, err: PathErrors,
                 state_nd: np.ndarray, disturbance: Disturbance) -> list[float]:
    """The values of ``spec.extras`` in order (see the module doc)."""
    if not spec.extras:
        return []
    u_rw, v_rw, u_c, v_c = onboard_disturbance(state_nd, disturbance)
    values = {"rudder_angle_rad": float(state_nd[DELTA]), "relative_wind_u_nd": u_rw,
              "relative_wind_v_nd": v_rw, "current_u_nd": u_c, "current_v_nd": v_c}
    out = []
    for name in spec.extras:
        if name == "next_turn_rad":
            out.append(next_turn_rad(manager, err))
        elif name == "next_segment_length_L":
            out.append(next_segment_length_L(manager, err))
        else:
            out.append(values[name])
    return out


def observe(manager: WaypointManager, state_nd: np.ndarray, spec: ObservationSpec,
            disturbance: Disturbance = CALM) -> tuple[np.ndarray, PathErrors, float]:
    """Advance ``manager`` (switching rule) at the ship's position and build the observation.

    Returns (obs float32 (spec.size,), the manager's PathErrors, chi_e [rad]). Used by the training
    environment and by :class:`kcs_drl_agent.controller.DDPGController`. ``disturbance``: the
    wind and current measured onboard (only the disturbance components use it). Raises
    ValueError for a state of the wrong shape or a non-finite position (WaypointManager).
    """
    s = check_state_nd(state_nd)
    err = manager.update(float(s[X]), float(s[Y]))
    chi = course_over_ground_rad(float(s[PSI]), float(s[U]), float(s[V]))
    chi_e = manager.course_error_rad(chi, err.path_angle_rad)
    extras = extra_values(spec, manager, err, s, disturbance)
    obs = build_observation(err.cross_track_error_L, chi_e, err.distance_to_waypoint_L,
                            s[R], spec, *extras)
    return obs, err, chi_e


def extra_values_batch(spec: ObservationSpec, manager: BatchedWaypointManager,
                       err: dict[str, np.ndarray], rows: np.ndarray, states_nd: np.ndarray,
                       disturbance: Union[Disturbance, Sequence[Disturbance]]
                       ) -> list[np.ndarray]:
    """:func:`extra_values` for the ships ``rows`` of a batched manager, arrays in order;
    ``disturbance``: one for every ship, or one per row (each ship in its own sea)."""
    out = []
    onboard = None
    for name in spec.extras:
        if name == "next_turn_rad":
            out.append(manager.next_turn_rad(rows, err["active_index"]))
        elif name == "next_segment_length_L":
            out.append(manager.next_segment_length_L(rows, err["active_index"]))
        elif name == "rudder_angle_rad":
            out.append(states_nd[:, DELTA].copy())
        else:                       # the onboard wind / current: the scalar formula per ship
            if onboard is None:
                each = ([disturbance] * len(states_nd) if isinstance(disturbance, Disturbance)
                        else disturbance)
                onboard = np.array([onboard_disturbance(s, d) for s, d in zip(states_nd, each)])
                onboard = onboard.reshape(len(states_nd), 4)
            j = ("relative_wind_u_nd", "relative_wind_v_nd", "current_u_nd",
                 "current_v_nd").index(name)
            out.append(onboard[:, j])
    return out


def observe_batch(manager: BatchedWaypointManager, states_nd: np.ndarray, spec: ObservationSpec,
                  idx: Optional[np.ndarray] = None,
                  disturbance: Union[Disturbance, Sequence[Disturbance]] = CALM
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
    extras = extra_values_batch(spec, manager, err, rows, s, disturbance)
    obs = build_observation(err["cross_track_error_L"], chi_e, err["distance_to_waypoint_L"],
                            s[:, R], spec, *extras)
    return obs, err, chi_e
