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

The ``preview`` kind (``ObservationSpec.kind``; not in the paper) sees the path ahead instead
of one segment. Components, in this order (``preview_names``):
  preview_<d>L_x_L, preview_<d>L_y_L   for each preview distance d [L] (increasing): the point
                         of the polyline at arclength s + d (s the ship's progress,
                         ``kcs_guidance.progress.PathProgress``; continued straight past the
                         end) relative to the ship, rotated into the body frame:
                         x_b = dN cos(psi) + dE sin(psi) (ahead), y_b = -dN sin(psi) +
                         dE cos(psi) (to starboard) [L]; NED in, body frame out
  path_cross_track_error_L  signed distance to the polyline within the progress window
                         (> 0: the ship to starboard of the path) [L]
  u_nd, v_nd             surge and sway speed (state[U], state[V]) [U_des]
  yaw_rate_nd            r' (state[R])
  rudder_angle_rad       actual rudder angle (state[DELTA]) [rad]
  last_command_rad       the rudder command held over the step just made (0 after a reset) [rad]
then any of relative_wind_u_nd, relative_wind_v_nd, current_u_nd, current_v_nd (as above).
The progress window (``ObservationSpec.window_L`` = (back, ahead) [L]) is part of the
definition. :func:`observe_preview_batch` computes it for rows of a batch of ships; the
controller calls the same function with one row (:func:`observe_preview`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np

from kcs_guidance.progress import (DEFAULT_WINDOW_AHEAD_L, DEFAULT_WINDOW_BACK_L, PathProgress,
                                   check_window)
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
#: observation kinds: the paper's (one segment) and the path ahead
KINDS: tuple[str, ...] = ("paper", "preview")
PREVIEW_CORE_NAMES: tuple[str, ...] = (
    "path_cross_track_error_L", "u_nd", "v_nd", "yaw_rate_nd", "rudder_angle_rad",
    "last_command_rad")
DISTURBANCE_NAMES: tuple[str, ...] = (
    "relative_wind_u_nd", "relative_wind_v_nd", "current_u_nd", "current_v_nd")
_PREVIEW_POINT = re.compile(r"preview_(.+)L_([xy])_L$")


def preview_names(distances_L: Sequence[float], disturbance: bool = False) -> tuple[str, ...]:
    """The component names of a preview observation with these preview distances [L]."""
    points = tuple(f"preview_{float(d):g}L_{axis}_L" for d in distances_L for axis in "xy")
    return points + PREVIEW_CORE_NAMES + (DISTURBANCE_NAMES if disturbance else ())


def preview_distances_from_names(names: Sequence[str]) -> tuple[float, ...]:
    """The preview distances [L] of a preview observation's names; ValueError naming the
    problem when they are not ``preview_names(d)`` + any disturbance names in order."""
    n_points = 0
    while n_points < len(names) and _PREVIEW_POINT.match(names[n_points]):
        n_points += 1
    pairs = [_PREVIEW_POINT.match(n) for n in names[:n_points]]
    try:
        d = tuple(float(m.group(1)) for m in pairs[::2])
    except ValueError:
        d = ()
    extras = tuple(names[n_points + len(PREVIEW_CORE_NAMES):])
    ok = (n_points >= 2 and n_points % 2 == 0 and all(np.isfinite(d)) and d[0] > 0
          and all(b > a for a, b in zip(d, d[1:]))
          and tuple(names[:n_points]) == preview_names(d)[:n_points]
          and tuple(names[n_points:n_points + len(PREVIEW_CORE_NAMES)]) == PREVIEW_CORE_NAMES
          and set(extras) <= set(DISTURBANCE_NAMES)
          and list(extras) == sorted(set(extras), key=DISTURBANCE_NAMES.index))
    if not ok:
        raise ValueError(
            "a preview observation's names must be preview_<d>L_x_L, preview_<d>L_y_L for "
            f"increasing distances d > 0, then {PREVIEW_CORE_NAMES}, then any of "
            f"{DISTURBANCE_NAMES} once each in that order, got {tuple(names)}")
    return d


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
    """Observation definition: kind, component names (fixed order) and the divisor of each.

    ``kind``: ``paper`` (the paper's four + EXTRA_NAMES) or ``preview`` (the path ahead, see
    the module doc; ``window_L`` = (back, ahead) [L] is its progress search window).
    """

    scale: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    names: tuple[str, ...] = OBSERVATION_NAMES
    kind: str = "paper"
    window_L: tuple[float, float] = (DEFAULT_WINDOW_BACK_L, DEFAULT_WINDOW_AHEAD_L)

    def __post_init__(self) -> None:
        object.__setattr__(self, "scale", tuple(float(s) for s in self.scale))
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "window_L", tuple(float(w) for w in self.window_L))
        if self.kind not in KINDS:
            raise ValueError(f"observation kind: unknown {self.kind!r}; known: {list(KINDS)}")
        if self.kind == "preview":
            object.__setattr__(self, "_distances", preview_distances_from_names(self.names))
            if len(self.window_L) != 2:
                raise ValueError(f"window_L needs (back, ahead) [L], got {self.window_L}")
            check_window(*self.window_L)
        else:
            _check_paper_names(self.names)
            object.__setattr__(self, "_distances", ())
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
        """The optional components beyond the kind's fixed ones."""
        if self.kind == "preview":
            return self.names[2 * len(self._distances) + len(PREVIEW_CORE_NAMES):]
        return self.names[len(OBSERVATION_NAMES):]

    @property
    def preview_distances_L(self) -> tuple[float, ...]:
        """The preview distances [L] (empty for the paper kind), read from the names."""
        return self._distances

    def to_dict(self) -> dict[str, Any]:
        if self.kind == "preview":
            return {"kind": "preview", "names": list(self.names), "scale": list(self.scale),
                    "window_L": list(self.window_L),
                    "definition": "obs[i] = raw[i] / scale[i]; raw = the path ahead in the "
                                  "body frame, the signed error to the polyline, u, v, r', "
                                  "rudder angle, last command (+ onboard disturbance) "
                                  "(kcs_drl_agent.observation, units in the names), progress "
                                  "from kcs_guidance.progress.PathProgress"}
        return {"names": list(self.names), "scale": list(self.scale),
                "definition": "obs[i] = raw[i] / scale[i]; raw = [d_c (L), chi_e (rad), "
                              "d_wp (L), r' (nd)] (paper eq. 4) + optional extras "
                              "(kcs_drl_agent.observation.EXTRA_NAMES, units in the names), "
                              "geometry from kcs_guidance.waypoints.WaypointManager"}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "ObservationSpec":
        kind = d.get("kind", "paper")
        if kind == "preview":
            return cls(scale=tuple(d["scale"]), names=tuple(d["names"]), kind=kind,
                       window_L=tuple(d["window_L"]))
        return cls(scale=tuple(d["scale"]), names=tuple(d["names"]), kind=kind)


def _check_paper_names(names: tuple[str, ...]) -> None:
    """ValueError naming the problem unless ``names`` is the paper's four + extras in order."""
    n0 = len(OBSERVATION_NAMES)
    unknown = [n for n in names if n not in OBSERVATION_NAMES + EXTRA_NAMES]
    if unknown:
        raise ValueError(f"observation names: unknown component(s) {unknown}; known: "
                         f"{list(OBSERVATION_NAMES + EXTRA_NAMES)}")
    extras = names[n0:]
    if names[:n0] != OBSERVATION_NAMES or list(extras) != sorted(set(extras),
                                                                 key=EXTRA_NAMES.index):
        raise ValueError(f"observation names must be {OBSERVATION_NAMES} followed by any of "
                         f"{EXTRA_NAMES} once each in that order, got {names}")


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
                onboard = onboard_disturbance_batch(states_nd, disturbance)
            out.append(onboard[:, DISTURBANCE_NAMES.index(name)])
    return out


def onboard_disturbance_batch(states_nd: np.ndarray,
                              disturbance: Union[Disturbance, Sequence[Disturbance]]
                              ) -> np.ndarray:
    """(R, 4) rows of :func:`onboard_disturbance` (the scalar formula per ship);
    ``disturbance``: one for every ship, or one per row."""
    each = ([disturbance] * len(states_nd) if isinstance(disturbance, Disturbance)
            else disturbance)
    onboard = np.array([onboard_disturbance(s, d) for s, d in zip(states_nd, each)])
    return onboard.reshape(len(states_nd), 4)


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


def observe_preview_batch(progress: PathProgress, states_nd: np.ndarray, spec: ObservationSpec,
                          last_command_rad: np.ndarray, rows: Optional[np.ndarray] = None,
                          disturbance: Union[Disturbance, Sequence[Disturbance]] = CALM
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Preview observation (module doc) of the ships ``rows`` (default all) of ``progress``.

    Advances their progress at the positions of ``states_nd`` (R, STATE_SIZE) and returns
    (obs float32 (R, spec.size), progress s (R,) [L], signed error e (R,) [L]).
    ``last_command_rad`` (R,): the command held over the step just made.
    """
    if spec.kind != "preview":
        raise ValueError(f"observe_preview_batch needs a preview observation, got {spec.kind!r}")
    s = np.asarray(states_nd, dtype=float)
    if s.ndim != 2 or s.shape[1] != STATE_SIZE:
        raise ValueError(f"states_nd must have shape (n, {STATE_SIZE}), got {s.shape}")
    rows = np.arange(progress.n) if rows is None else np.asarray(rows, dtype=np.int64)
    prog_s, e, _ = progress.update(rows, s[:, X], s[:, Y])
    pts = progress.points_ahead(rows, np.asarray(spec.preview_distances_L))      # (R, P, 2)
    dn = pts[..., 0] - s[:, X, None]
    de = pts[..., 1] - s[:, Y, None]
    c, sn = np.cos(s[:, PSI])[:, None], np.sin(s[:, PSI])[:, None]
    body = np.stack((dn * c + de * sn, -dn * sn + de * c), axis=-1)             # (R, P, 2)
    cols = [body.reshape(len(rows), -1), e[:, None], s[:, [U, V, R, DELTA]],
            np.asarray(last_command_rad, dtype=float).reshape(-1, 1)]
    if spec.extras:
        onboard = onboard_disturbance_batch(s, disturbance)
        cols.append(onboard[:, [DISTURBANCE_NAMES.index(n) for n in spec.extras]])
    raw = np.concatenate(cols, axis=1)
    return (raw / spec.scale_array).astype(np.float32), prog_s, e


def observe_preview(progress: PathProgress, state_nd: np.ndarray, spec: ObservationSpec,
                    last_command_rad: float, disturbance: Disturbance = CALM
                    ) -> tuple[np.ndarray, float, float]:
    """:func:`observe_preview_batch` for a one-ship ``progress`` (the controller's path):
    (obs float32 (spec.size,), progress s [L], signed error e [L])."""
    s = check_state_nd(state_nd)
    obs, prog_s, e = observe_preview_batch(progress, s.reshape(1, -1), spec,
                                           np.array([last_command_rad]), None, disturbance)
    return obs[0], float(prog_s[0]), float(e[0])
