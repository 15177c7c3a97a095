"""Waypoint manager: active segment, switching rule, path errors (pure core, no rclpy).

Frame NED (x north, y east), lengths in ship lengths L, angles in rad clockwise from north.

The path is the polyline start -> wp_1 -> ... -> wp_M. Segment k runs from p_{k-1} to p_k
(p_0 = the start position), with path-tangential angle pi_p = atan2(dy, dx) and, for the
ship at (x, y) (Fossen 2021, Ch. 12, along- and cross-track errors of a straight line):

    x_e =  (x - x_{k-1}) cos(pi_p) + (y - y_{k-1}) sin(pi_p)     along-track  [L]
    y_e = -(x - x_{k-1}) sin(pi_p) + (y - y_{k-1}) cos(pi_p)     cross-track  [L]

y_e > 0: the ship is to starboard (right) of the segment direction.

Switching rule (both tests, whichever comes first), applied to the active waypoint p_k:
  1. circle of acceptance: |p - p_k| <= R, with R = ``switch_radius_L`` for intermediate
     waypoints and R = ``final_radius_L`` for the last one;
  2. passing the normal: x_e >= |p_k - p_{k-1}|, i.e. the ship has crossed the line through
     p_k perpendicular to the segment.
The circle lets the ship start its turn before the corner (the lookahead guidance needs the
next segment early to avoid overshoot); the normal test guarantees that a waypoint missed by
more than R is still passed, so the ship never circles back to chase it. Reaching the last
waypoint sets ``finished``; the errors then stay those of the last segment.

Switching rule "wheel_over" (``WaypointManager(switching_rule="wheel_over")``, the scalar
manager only; ``BatchedWaypointManager`` keeps the rule above): an intermediate waypoint p_k
is passed when the along-track distance still to go, |p_k - p_{k-1}| - x_e, falls to its
wheel-over distance d_wo = R tan(theta_k / 2) + lag (``kcs_guidance.wheelover``, eq. (1);
theta_k the heading change at p_k, R the model's steady turning radius at
``wheel_over_rudder_deg``), whatever the ship's lateral offset; passing the normal is the
case d_wo = 0. The last waypoint keeps the circle ``final_radius_L`` and the normal test;
``switch_radius_L`` is not used.
"""

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from kcs_guidance.paths import MIN_SEGMENT_L, PathError, validate_waypoints
from kcs_guidance.wheelover import (DEFAULT_WHEEL_OVER_LAG_L, check_rudder_deg,
                                    switch_distances_L)
from kcs_common.angles import ssa

#: Default circle of acceptance for intermediate waypoints [L]: one lookahead distance (2 L).
DEFAULT_SWITCH_RADIUS_L = 2.0
#: Default circle of acceptance for the last waypoint [L]: the paper's success region (0.5 L).
DEFAULT_FINAL_RADIUS_L = 0.5
#: Switching rules of :class:`WaypointManager`; the first is the default.
SWITCHING_RULES = ("acceptance", "wheel_over")
#: Default rudder angle whose steady turning radius sets the wheel-over distance [deg]: the
#: rudder limit (35 deg).
DEFAULT_WHEEL_OVER_RUDDER_DEG = 35.0


@dataclass(frozen=True)
class PathErrors:
    """Path-following errors for one position, w.r.t. the active segment.

    ``active_index`` is the 0-based index of the active (target) waypoint in the waypoint
    array; lengths in L, angles in rad. ``course_error_rad`` = ssa(chi - pi_p) when a course
    was given to ``update``, else NaN.
    """

    active_index: int
    path_angle_rad: float
    cross_track_error_L: float
    along_track_L: float
    segment_length_L: float
    distance_to_waypoint_L: float
    finished: bool
    switched: bool
    course_error_rad: float = math.nan


def course_over_ground_rad(psi_rad: float, u_nd: float, v_nd: float) -> float:
    """Course over ground chi = ssa(psi + atan2(v, u)) [rad] (no current; Fossen 2021 Ch. 2)."""
    return float(ssa(psi_rad + math.atan2(v_nd, u_nd)))


def path_geometry(waypoints_L: np.ndarray, start_xy_L: Sequence[float], switch_radius_L: float,
                  final_radius_L: float):
    """Vertices (M+1, 2), angles pi_p (M,) [rad], lengths (M,) and circle radii (M,) [L].

    The one check and set-up of a path for both managers. Raises ``PathError`` for an invalid
    path and ``ValueError`` when a segment is not longer than its waypoint's circle of
    acceptance (the circle would already hold the previous waypoint; Fossen's feasibility
    criterion R < segment length).
    """
    wp = validate_waypoints(waypoints_L, start_xy_L=start_xy_L)
    vertices = np.vstack((np.asarray(start_xy_L, dtype=float).reshape(1, 2), wp))
    angle, length, radius = _segment_geometry(vertices, switch_radius_L, final_radius_L)
    bad = length <= radius
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"segment {i + 1} is {length[i]:.3g} L long, not longer than the "
                         f"circle of acceptance {radius[i]:.3g} L of waypoint {i + 1}")
    return vertices, angle, length, radius


def path_geometry_batch(waypoints_L: np.ndarray, start_xy_L: np.ndarray,
                        switch_radius_L: float, final_radius_L: float):
    """:func:`path_geometry` of R paths of M waypoints each at once: waypoints (R, M, 2) and
    starts (R, 2) [L] give vertices (R, M+1, 2), angles (R, M) [rad], lengths and radii
    (R, M) [L], the same values row by row (element-wise formulas). The same checks: the first
    path that fails one is handed to :func:`path_geometry`, which raises its error."""
    wp = np.asarray(waypoints_L, dtype=float)
    start = np.asarray(start_xy_L, dtype=float)
    if wp.ndim != 3 or wp.shape[1] < 1 or wp.shape[2] != 2 or start.shape != (len(wp), 2):
        raise PathError(f"need waypoints (R, M >= 1, 2) and starts (R, 2), got {wp.shape} "
                        f"and {start.shape}")
    vertices = np.concatenate((start[:, None, :], wp), axis=1)
    angle, length, radius = _segment_geometry(vertices, switch_radius_L, final_radius_L)
    # NaN compares False, so a non-finite path fails here too
    ok = (length >= MIN_SEGMENT_L) & (length > radius)
    if not ok.all():
        i = int(np.argmin(ok.all(axis=1)))
        path_geometry(wp[i], start[i], switch_radius_L, final_radius_L)
        raise PathError(f"path {i} is not valid (waypoints {wp[i].tolist()})")   # not reached
    return vertices, angle, length, radius


def _segment_geometry(vertices: np.ndarray, switch_radius_L: float, final_radius_L: float):
    """Angles in [-pi, pi) [rad], lengths and circle radii [L] of the segments of vertices
    (..., M+1, 2): the radius of the last waypoint is ``final_radius_L``."""
    dx = vertices[..., 1:, 0] - vertices[..., :-1, 0]
    dy = vertices[..., 1:, 1] - vertices[..., :-1, 1]
    length = np.hypot(dx, dy)
    radius = np.full(length.shape, float(switch_radius_L))
    radius[..., -1] = float(final_radius_L)
    return ssa(np.arctan2(dy, dx)), length, radius


class WaypointManager:
    """Active segment, switching (circle of acceptance OR passing the normal, or the
    wheel-over rule) and errors.

    Explicit state: the waypoints, the start, the active index and the finished flag, set by
    ``reset`` and advanced only by ``update``. ``switching_rule`` is one of SWITCHING_RULES;
    ``wheel_over_rudder_deg`` [deg] in (0, 35] and ``wheel_over_lag_L`` [L] >= 0 set the
    wheel-over distances (used by "wheel_over" only).
    """

    def __init__(self, switch_radius_L: float = DEFAULT_SWITCH_RADIUS_L,
                 final_radius_L: float = DEFAULT_FINAL_RADIUS_L,
                 switching_rule: str = SWITCHING_RULES[0],
                 wheel_over_rudder_deg: float = DEFAULT_WHEEL_OVER_RUDDER_DEG,
                 wheel_over_lag_L: float = DEFAULT_WHEEL_OVER_LAG_L) -> None:
        for name, v in (("switch_radius_L", switch_radius_L), ("final_radius_L", final_radius_L)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        if switching_rule not in SWITCHING_RULES:
            raise ValueError(f"switching_rule must be one of {list(SWITCHING_RULES)}, got "
                             f"{switching_rule!r}")
        check_rudder_deg(wheel_over_rudder_deg)
        if not (isinstance(wheel_over_lag_L, (int, float)) and math.isfinite(wheel_over_lag_L)
                and wheel_over_lag_L >= 0.0):
            raise ValueError(f"wheel_over_lag_L must be finite and >= 0, got "
                             f"{wheel_over_lag_L!r}")
        self.switch_radius_L = float(switch_radius_L)
        self.final_radius_L = float(final_radius_L)
        self.switching_rule = switching_rule
        self.wheel_over_rudder_deg = float(wheel_over_rudder_deg)
        self.wheel_over_lag_L = float(wheel_over_lag_L)
        self._vertices = np.zeros((0, 2))
        self._wheel_over_L = np.zeros(0)
        self._k = 0
        self._finished = False

    # ---------------------------------------------------------------- state
    def reset(self, waypoints_L: np.ndarray, start_xy_L: Sequence[float]) -> None:
        """Set the path start -> waypoints and make wp_1 active.

        Raises ``PathError`` for an invalid path and ``ValueError`` when a segment is not longer
        than its waypoint's circle of acceptance (the circle would already hold the previous
        waypoint; Fossen's feasibility criterion R < segment length). Under "wheel_over" the
        intermediate circles are not used (radius 0) and the wheel-over distances are set.
        """
        wheel_over = self.switching_rule == "wheel_over"
        switch_radius_L = self.final_radius_L if wheel_over else self.switch_radius_L
        self._vertices, self._angle, self._length, self._radius = path_geometry(
            waypoints_L, start_xy_L, switch_radius_L, self.final_radius_L)
        # x_e >= length - 0.0 is the normal test itself, so "acceptance" is unchanged
        self._wheel_over_L = np.zeros(len(self._length))
        if wheel_over:
            self._radius[:-1] = 0.0
            self._wheel_over_L = switch_distances_L(self._angle, self._length,
                                                    self.wheel_over_rudder_deg,
                                                    self.wheel_over_lag_L)
        self._k = 0
        self._finished = False

    @property
    def waypoints_L(self) -> np.ndarray:
        """Waypoints (M, 2) [L] (a copy)."""
        return self._vertices[1:].copy()

    @property
    def start_xy_L(self) -> np.ndarray:
        """Start position (2,) [L] (a copy)."""
        return self._vertices[0].copy()

    @property
    def n_waypoints(self) -> int:
        """Number of waypoints M."""
        return max(len(self._vertices) - 1, 0)

    @property
    def active_index(self) -> int:
        """0-based index of the active waypoint."""
        return self._k

    @property
    def n_reached(self) -> int:
        """Number of waypoints reached (switched past) so far."""
        return self._k + (1 if self._finished else 0)

    @property
    def finished(self) -> bool:
        """True once the last waypoint has been reached."""
        return self._finished

    @property
    def path_angle_rad(self) -> float:
        """Path-tangential angle pi_p of the active segment [rad]."""
        return float(self._angle[self._k])

    @property
    def wheel_over_distances_L(self) -> np.ndarray:
        """Distance before each waypoint at which it is passed along-track (M,) [L]: the
        wheel-over distances under "wheel_over", 0 (the normal) under "acceptance"."""
        return self._wheel_over_L.copy()

    # ---------------------------------------------------------------- geometry
    def _errors(self, k: int, x_L: float, y_L: float):
        x0, y0 = self._vertices[k]
        a = self._angle[k]
        c, s = math.cos(a), math.sin(a)
        dx, dy = x_L - x0, y_L - y0
        x_e = dx * c + dy * s
        y_e = -dx * s + dy * c
        xk, yk = self._vertices[k + 1]
        return x_e, y_e, math.hypot(x_L - xk, y_L - yk)

    def update(self, x_L: float, y_L: float, course_rad: Optional[float] = None) -> PathErrors:
        """Apply the switching rule at position (x_L, y_L) [L] and return the path errors.

        Several waypoints may be passed in one call (e.g. after a long step); the last one sets
        ``finished``. With ``course_rad`` (course over ground chi [rad]) the errors include
        the course error w.r.t. the segment active after switching.
        """
        if self.n_waypoints == 0:
            raise RuntimeError("WaypointManager.update called before reset")
        if not (math.isfinite(x_L) and math.isfinite(y_L)):
            raise ValueError(f"position must be finite, got ({x_L!r}, {y_L!r})")
        switched = False
        x_e, y_e, dist = self._errors(self._k, x_L, y_L)
        while not self._finished:
            k = self._k
            if not (dist <= self._radius[k] or x_e >= self._length[k] - self._wheel_over_L[k]):
                break
            if k == self.n_waypoints - 1:
                self._finished = True
            else:
                self._k = k + 1
                switched = True
                x_e, y_e, dist = self._errors(self._k, x_L, y_L)
        k = self._k
        pi_p = float(self._angle[k])
        chi_e = math.nan if course_rad is None else float(ssa(course_rad - pi_p))
        return PathErrors(active_index=k, path_angle_rad=pi_p,
                          cross_track_error_L=float(y_e), along_track_L=float(x_e),
                          segment_length_L=float(self._length[k]),
                          distance_to_waypoint_L=float(dist), finished=self._finished,
                          switched=switched, course_error_rad=chi_e)

    def course_error_rad(self, course_rad: float, path_angle_rad: Optional[float] = None
                         ) -> float:
        """Course error chi_e = ssa(chi - pi_p) [rad] w.r.t. the active segment (or ``pi_p``)."""
        pi_p = self.path_angle_rad if path_angle_rad is None else path_angle_rad
        return float(ssa(course_rad - pi_p))


class BatchedWaypointManager:
    """N independent :class:`WaypointManager` s as arrays: the same switching rule and errors,
    one numpy pass for all ships (the batched training environment).

    Ship i's path is set by ``reset(i, waypoints_L, start_xy_L)`` (the same checks as
    ``WaypointManager.reset``, via :func:`path_geometry`); ``update(x_L, y_L)`` applies the
    switching rule to every ship (or the rows ``idx``) and returns the errors as arrays.
    Segment cosines and sines are taken once per path (``math.cos``, as the scalar manager).
    """

    def __init__(self, n: int, switch_radius_L: float = DEFAULT_SWITCH_RADIUS_L,
                 final_radius_L: float = DEFAULT_FINAL_RADIUS_L, max_waypoints: int = 1) -> None:
        WaypointManager(switch_radius_L, final_radius_L)          # validates the radii
        self.n = int(n)
        self.switch_radius_L = float(switch_radius_L)
        self.final_radius_L = float(final_radius_L)
        self._alloc(max(int(max_waypoints), 1))
        self.n_waypoints = np.zeros(self.n, dtype=np.int64)
        self.active_index = np.zeros(self.n, dtype=np.int64)
        self.finished = np.zeros(self.n, dtype=bool)

    def _alloc(self, m: int) -> None:
        old = getattr(self, "_start", None)
        self._m = m
        shapes = {"_start": (self.n, m, 2), "_end": (self.n, m, 2), "_angle": (self.n, m),
                  "_cos": (self.n, m), "_sin": (self.n, m), "_length": (self.n, m),
                  "_radius": (self.n, m)}
        for name, shape in shapes.items():
            new = np.zeros(shape)
            if old is not None:
                prev = getattr(self, name)
                new[:, :prev.shape[1]] = prev
            setattr(self, name, new)

    def reset(self, i: int, waypoints_L: np.ndarray, start_xy_L: Sequence[float]) -> None:
        """Ship i: path start -> waypoints, wp_1 active (errors as ``WaypointManager.reset``)."""
        geometry = path_geometry(waypoints_L, start_xy_L, self.switch_radius_L,
                                 self.final_radius_L)
        self._set_rows(np.array([i]), *(a[None] for a in geometry))

    def reset_rows(self, rows: np.ndarray, waypoints_L: np.ndarray, start_xy_L: np.ndarray
                   ) -> None:
        """:meth:`reset` of the ships ``rows`` (R,) at once: waypoints (R, M, 2), starts (R, 2)
        [L] (:func:`path_geometry_batch`; the same checks and values as R calls of reset)."""
        self._set_rows(np.asarray(rows, dtype=np.int64), *path_geometry_batch(
            waypoints_L, start_xy_L, self.switch_radius_L, self.final_radius_L))

    def _set_rows(self, rows, vertices, angle, length, radius) -> None:
        m = angle.shape[1]
        if m > self._m:
            self._alloc(m)
        self._start[rows, :m] = vertices[:, :-1]
        self._end[rows, :m] = vertices[:, 1:]
        self._angle[rows, :m] = angle
        # math.cos, as the scalar manager (numpy's cos may round differently)
        self._cos[rows, :m] = np.array([math.cos(a) for a in angle.flat]).reshape(angle.shape)
        self._sin[rows, :m] = np.array([math.sin(a) for a in angle.flat]).reshape(angle.shape)
        self._length[rows, :m] = length
        self._radius[rows, :m] = radius
        self.n_waypoints[rows] = m
        self.active_index[rows] = 0
        self.finished[rows] = False

    def waypoints_L(self, i: int) -> np.ndarray:
        """Ship i's waypoints (M, 2) [L] (a copy)."""
        return self._end[i, :self.n_waypoints[i]].copy()

    def _errors(self, rows: np.ndarray, k: np.ndarray, x_L: np.ndarray, y_L: np.ndarray):
        dx = x_L - self._start[rows, k, 0]
        dy = y_L - self._start[rows, k, 1]
        c, s = self._cos[rows, k], self._sin[rows, k]
        return (dx * c + dy * s, -dx * s + dy * c,
                np.hypot(x_L - self._end[rows, k, 0], y_L - self._end[rows, k, 1]))

    def update(self, x_L: np.ndarray, y_L: np.ndarray, idx: Optional[np.ndarray] = None
               ) -> dict[str, np.ndarray]:
        """Switching rule at positions (len(idx),) [L] of the ships ``idx`` (default all).

        Returns arrays: ``active_index``, ``path_angle_rad``, ``cross_track_error_L``,
        ``along_track_L``, ``segment_length_L``, ``distance_to_waypoint_L``, ``finished``,
        ``switched`` (the fields of :class:`PathErrors`).
        """
        rows = np.arange(self.n) if idx is None else np.asarray(idx, dtype=np.int64)
        x = np.asarray(x_L, dtype=float)
        y = np.asarray(y_L, dtype=float)
        if not (np.isfinite(x).all() and np.isfinite(y).all()):
            raise ValueError("positions must be finite")
        k = self.active_index[rows]
        fin = self.finished[rows]
        switched = np.zeros(len(rows), dtype=bool)
        x_e, y_e, dist = self._errors(rows, k, x, y)
        live = ~fin
        while True:
            hit = live & ((dist <= self._radius[rows, k]) | (x_e >= self._length[rows, k]))
            if not hit.any():
                break
            last = k == self.n_waypoints[rows] - 1
            fin = fin | (hit & last)
            live = hit & ~last
            k = np.where(live, k + 1, k)
            switched |= live
            x_e, y_e, dist = self._errors(rows, k, x, y)
        self.active_index[rows] = k
        self.finished[rows] = fin
        return {"active_index": k, "path_angle_rad": self._angle[rows, k],
                "cross_track_error_L": y_e, "along_track_L": x_e,
                "segment_length_L": self._length[rows, k], "distance_to_waypoint_L": dist,
                "finished": fin, "switched": switched}

    def next_segment_length_L(self, idx: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Length of the segment after the active waypoint k [L]; 0 on the last one."""
        has_next = k + 1 < self.n_waypoints[idx]
        return np.where(has_next, self._length[idx, np.minimum(k + 1, self._m - 1)], 0.0)

    def next_turn_rad(self, idx: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Heading change at the active waypoint k to the next segment [rad]; 0 on the last."""
        has_next = k + 1 < self.n_waypoints[idx]
        nxt = np.minimum(k + 1, self._m - 1)
        turn = ssa(self._angle[idx, nxt] - self._angle[idx, k])
        return np.where(has_next, turn, 0.0)
