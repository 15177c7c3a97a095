"""Arclength progress along a polyline: windowed closest point, signed error, points ahead.

Pure core (numpy, no rclpy), for n ships at once (one ship is n = 1: the same code). Frame NED
(x north, y east), lengths in ship lengths L.

The path is the polyline v_0 (the start) -> v_1 -> ... -> v_M with cumulative arclength
s_0 = 0, s_k = s_{k-1} + |v_k - v_{k-1}| and total length S = s_M. For a ship at p with
progress s_prev, :meth:`PathProgress.update` takes the closest point of the part of the
polyline whose arclength lies in the search window [s_prev - back_L, s_prev + ahead_L]:

    on segment k (a = v_{k-1}, d = v_k - v_{k-1}, l = |d|), t in [t_lo, t_hi]:
        t_lo = clip((s_prev - back_L - s_{k-1}) / l, 0, 1)
        t_hi = clip((s_prev + ahead_L - s_{k-1}) / l, 0, 1)
        t* = clip((p - a) . d / l^2, t_lo, t_hi),  q = a + t* d,  s_q = s_{k-1} + t* l
    the segment of least |p - q| wins (the first on a tie);
    progress  s = max(s_prev, s_q)                              (monotone)
    error     e = sign(t_x (p - q)_y - t_y (p - q)_x) |p - q|   (> 0: to starboard of the path)
    with t = d, or where q is an inner vertex the sum of the unit directions of the two
    segments meeting there (the outside of a turn is one side, whichever segment owns q).

The window keeps a path that crosses itself (the eight) from jumping to the other branch,
and the max() keeps the progress from running back when the ship drifts astern of it;
``ahead_L`` must exceed the distance sailed between two updates (0.36 L per 0.3 of
non-dimensional time at 1.2 U_des), or the progress lags behind the ship (it catches up by at
most ``ahead_L`` per update). The error is to the windowed polyline, so across a corner it
is the distance to the nearer leg, not to the active segment of a waypoint manager.

:meth:`PathProgress.points_ahead` gives the points at arclength s + d_j; past the end the
polyline is continued straight along its last segment (the ship is never drawn to the end
point as to a target).

:func:`end_reached` is the end of a path by progress, the one rule of every controller that
follows the path by its arclength (the NMPC, the preview policies, their training env): the
closest point has passed the end of the last segment (its normal), or the ship is within the
final circle of acceptance while its progress is on the last segment. A corner cut wider
than a waypoint manager's circle then still ends the path, as the progress says it has.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from kcs_guidance.paths import PathError, validate_waypoints

#: Default search window behind and ahead of the progress [L].
DEFAULT_WINDOW_BACK_L = 1.0
DEFAULT_WINDOW_AHEAD_L = 3.0


def check_window(back_L: float, ahead_L: float) -> tuple[float, float]:
    """The window as floats; ValueError naming the field for a negative or non-finite one."""
    for name, v in (("window_back_L", back_L), ("window_ahead_L", ahead_L)):
        if not (np.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
    if ahead_L <= 0.0:
        raise ValueError(f"window_ahead_L must be > 0, got {ahead_L!r}")
    return float(back_L), float(ahead_L)


#: slack of the "progress at the path's length" test [L] (cumulative sums of the segments)
_END_EPS_L = 1e-9


def end_reached(s_L, length_L, last_segment_s_L, distance_to_end_L, final_radius_L: float):
    """Whether a path is finished by progress (see the module doc); arrays or floats [L].

    ``s_L``: the progress; ``length_L``: the path's length; ``last_segment_s_L``: the
    arclength where its last segment starts; ``distance_to_end_L``: from the ship to the last
    waypoint; ``final_radius_L``: the last waypoint's circle of acceptance.
    """
    s = np.asarray(s_L, dtype=float)
    out = (s >= np.asarray(length_L) - _END_EPS_L) | (
        (np.asarray(distance_to_end_L) <= final_radius_L) & (s >= np.asarray(last_segment_s_L)))
    return bool(out) if out.ndim == 0 else out


class PathProgress:
    """Progress s [L] of ``n`` ships along their own polylines (see the module doc).

    ``reset_rows(rows, vertices)`` sets paths (start vertex included) and s = 0;
    ``update(rows, x_L, y_L)`` advances the progress and returns (s, e, segment index);
    ``points_ahead(rows, distances_L)`` the NED points at s + d.
    """

    def __init__(self, n: int, window_back_L: float = DEFAULT_WINDOW_BACK_L,
                 window_ahead_L: float = DEFAULT_WINDOW_AHEAD_L, max_vertices: int = 2) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = int(n)
        self.window_back_L, self.window_ahead_L = check_window(window_back_L, window_ahead_L)
        self._alloc(max(2, int(max_vertices)) - 1)
        self.s_L = np.zeros(self.n)
        self.total_length_L = np.zeros(self.n)

    def _alloc(self, m: int) -> None:
        """Room for m segments per ship; padding segments have zero length and are masked."""
        self._a = np.zeros((self.n, m, 2))
        self._d = np.zeros((self.n, m, 2))
        self._len = np.ones((self.n, m))
        self._s0 = np.full((self.n, m), np.inf)
        self._valid = np.zeros((self.n, m), dtype=bool)
        self.n_segments = np.zeros(self.n, dtype=np.int64)

    def reset_rows(self, rows: Sequence[int], vertices_L: Sequence[np.ndarray]) -> None:
        """Paths of the ships ``rows``: vertices (V_i >= 2, 2) [L] each, start first; s = 0.

        Raises ``PathError`` for a polyline with a non-finite vertex or a too short segment.
        """
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        if len(vertices_L) != len(rows):
            raise ValueError(f"{len(rows)} rows but {len(vertices_L)} paths")
        full = []
        for v in vertices_L:
            v = np.asarray(v, dtype=float)
            if v.ndim != 2 or v.shape[0] < 2 or v.shape[1] != 2:
                raise PathError(f"a path needs vertices (V >= 2, 2), start first; got {v.shape}")
            full.append(np.vstack((v[:1], validate_waypoints(v[1:], start_xy_L=v[0]))))
        m = max(len(v) - 1 for v in full)
        if m > self._a.shape[1]:
            old = (self._a, self._d, self._len, self._s0, self._valid, self.n_segments)
            self._alloc(m)
            k = old[0].shape[1]
            self._a[:, :k], self._d[:, :k], self._len[:, :k] = old[0], old[1], old[2]
            self._s0[:, :k], self._valid[:, :k], self.n_segments[:] = old[3], old[4], old[5]
        for i, v in zip(rows.tolist(), full):
            self._set_row(i, v)

    def _set_row(self, i: int, v: np.ndarray) -> None:
        d = v[1:] - v[:-1]
        length = np.hypot(d[:, 0], d[:, 1])
        k = len(d)
        self._a[i] = 0.0
        self._d[i] = 0.0
        self._len[i] = 1.0
        self._s0[i] = np.inf
        self._valid[i] = False
        self._a[i, :k], self._d[i, :k], self._len[i, :k] = v[:-1], d, length
        self._s0[i, :k] = np.concatenate(([0.0], np.cumsum(length)[:-1]))
        self._valid[i, :k] = True
        self.n_segments[i] = k
        self.total_length_L[i] = float(length.sum())
        self.s_L[i] = 0.0

    def update(self, rows: Optional[np.ndarray], x_L: np.ndarray, y_L: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the progress of ships ``rows`` (None: all) at positions (R,) [L].

        Returns (s (R,) [L], signed error e (R,) [L], > 0 to starboard, index of the segment
        holding the closest point (R,), 0-based); see the module doc for the formulas.
        """
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        p = np.stack((np.asarray(x_L, dtype=float).reshape(-1),
                      np.asarray(y_L, dtype=float).reshape(-1)), axis=-1)       # (R, 2)
        if not np.isfinite(p).all():
            raise ValueError("positions must be finite")
        a, d, length, s0 = self._a[rows], self._d[rows], self._len[rows], self._s0[rows]
        s_prev = self.s_L[rows]
        lo = (s_prev - self.window_back_L)[:, None]
        hi = (s_prev + self.window_ahead_L)[:, None]
        inside = self._valid[rows] & (s0 <= hi) & (s0 + length >= lo)
        t_lo = np.clip((lo - s0) / length, 0.0, 1.0)
        t_hi = np.clip((hi - s0) / length, 0.0, 1.0)
        rx, ry = p[:, 0, None] - a[..., 0], p[:, 1, None] - a[..., 1]         # (R, S)
        dx, dy = d[..., 0], d[..., 1]
        t = np.minimum(np.maximum((rx * dx + ry * dy) / (length * length), t_lo), t_hi)
        ex, ey = rx - t * dx, ry - t * dy
        dist2 = np.where(inside, ex * ex + ey * ey, np.inf)
        j = np.argmin(dist2, axis=1)
        r = np.arange(len(rows))
        tx, ty = self._tangent(rows, j, t[r, j])
        cross = tx * ey[r, j] - ty * ex[r, j]
        dist = np.sqrt(dist2[r, j])
        e = np.where(cross < 0.0, -dist, dist)
        s = np.maximum(s_prev, s0[r, j] + t[r, j] * length[r, j])
        self.s_L[rows] = s
        return s, e, j

    def _tangent(self, rows: np.ndarray, j: np.ndarray, t: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Direction at the closest point: the segment's, or at an inner vertex the sum of the
        unit directions of the two segments that meet there (the side of a point near a sharp
        corner is then the same whichever segment the tie goes to)."""
        u = self._d[rows] / self._len[rows][..., None]                       # (R, S, 2)
        r = np.arange(len(rows))
        last = self.n_segments[rows] - 1
        nxt = np.where((t >= 1.0) & (j < last), np.minimum(j + 1, last), -1)
        prv = np.where((t <= 0.0) & (j > 0), j - 1, -1)
        tan = u[r, j].copy()
        for other in (nxt, prv):
            hit = other >= 0
            tan[hit] += u[r[hit], other[hit]]
        return tan[:, 0], tan[:, 1]

    def points_ahead(self, rows: Optional[np.ndarray], distances_L: np.ndarray) -> np.ndarray:
        """NED points (R, P, 2) [L] at arclength s + d for d in ``distances_L`` (P,) (>= 0),
        the polyline continued straight along its last segment past its end."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        target = self.s_L[rows, None] + np.asarray(distances_L, dtype=float)[None, :]  # (R, P)
        s0 = self._s0[rows]                                                     # (R, S)
        k = (s0[:, None, :] <= target[..., None]).sum(axis=-1) - 1               # (R, P)
        k = np.clip(k, 0, self.n_segments[rows, None] - 1)
        r = np.arange(len(rows))[:, None]
        t = (target - s0[r, k]) / self._len[rows][r, k]
        return self._a[rows][r, k] + t[..., None] * self._d[rows][r, k]

    def end_reached(self, rows: Optional[np.ndarray], x_L: np.ndarray, y_L: np.ndarray,
                    final_radius_L: float) -> np.ndarray:
        """:func:`end_reached` of ships ``rows`` (None: all) at positions (R,) [L], on the
        progress of the last :meth:`update` (R,) bool."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        last = self.n_segments[rows] - 1
        r = np.arange(len(rows))
        end = self._a[rows][r, last] + self._d[rows][r, last]
        dist = np.hypot(np.asarray(x_L, dtype=float).reshape(-1) - end[:, 0],
                        np.asarray(y_L, dtype=float).reshape(-1) - end[:, 1])
        return np.asarray(end_reached(self.s_L[rows], self.total_length_L[rows],
                                      self._s0[rows][r, last], dist, final_radius_L),
                          dtype=bool).reshape(-1)
