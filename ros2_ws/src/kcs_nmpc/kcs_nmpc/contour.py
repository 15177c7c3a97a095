"""Contour error to a polyline path, linearised for the NMPC's Gauss-Newton QP (pure numpy).

The contour error of a position p is its distance to the nearest point q of the polyline
(the metric of ``kcs_guidance.metrics``: distance to the planned path, corners cut count as
close), searched in a window of arclength [s_lo, s_hi] so that parts of the path far behind
or far ahead (a closed ellipse, an eight crossing itself) are not taken for the nearest one.
Linearised at a predicted position p_bar with nearest point q_bar (Gauss-Newton on the
distance function):

    e(p) ~= n . (p - q_bar),   n = segment normal (starboard) where q_bar is inside a segment,
                               n = (p_bar - q_bar) / |p_bar - q_bar| where q_bar is a vertex,

exact for a straight segment (the signed cross-track error, > 0 to starboard) and for the
distance to a vertex at p_bar. One exception, on the outside of a corner: a position whose
nearest point is the END vertex v of its segment (it has run past the corner) is referred to
the point q = v + |p_bar - v| t_next on the next segment (t_next its direction), the corner
"unfolded". The plain distance to v has no first-order sensitivity to the rudder for a ship
running straight at the corner (turning either way brings it closer by the same second-order
amount), so the Gauss-Newton step would never start the turn; the unfolded point pulls the
prediction sideways, onto the next leg. The owning angle returned is then the next
segment's (the heading the ship should have there).

The lag error of a contouring MPC (progress of q along the path against a path parameter)
is zero by construction here: q is the projection itself, and the speed is not a decision
(fixed propeller revolutions). Beyond the last waypoint the last segment is extended
straight (``extension_L``), so a horizon that reaches past the end of the path keeps a
reference. Lengths in L, NED (x north, y east).
"""

from dataclasses import dataclass

import numpy as np

_EPS_L = 1e-9


@dataclass(frozen=True)
class Projection:
    """Nearest points of K positions: q (K, 2) [L], normals n (K, 2), contour errors e (K,)
    [L] (= n . (p - q)), arclength s (K,) [L] and the owning segment's angle (K,) [rad]."""

    q_L: np.ndarray
    normal: np.ndarray
    error_L: np.ndarray
    s_L: np.ndarray
    path_angle_rad: np.ndarray


class ContourPath:
    """The polyline start -> waypoints, its last segment extended by ``extension_L`` [L]."""

    def __init__(self, vertices_L: np.ndarray, extension_L: float) -> None:
        v = np.asarray(vertices_L, dtype=float).reshape(-1, 2)
        d = np.diff(v, axis=0)
        length = np.hypot(d[:, 0], d[:, 1])
        keep = length > _EPS_L
        if not keep.any():
            raise ValueError("the path needs at least one segment of non-zero length")
        d, length, start = d[keep], length[keep], v[:-1][keep]
        unit = d / length[:, None]
        end = start[-1] + d[-1]
        start = np.vstack((start, end))
        unit = np.vstack((unit, unit[-1]))
        length = np.append(length, float(extension_L))
        self.length_L = float(length[:-1].sum())   #: planned path length (no extension) [L]
        self.end_L = end                              #: the last waypoint [L]
        #: arclength where the last (real) segment starts [L]
        self.last_segment_s_L = float(length[:-2].sum())
        self._a = start
        self._u = unit
        self._len = length
        self._s0 = np.concatenate(([0.0], np.cumsum(length)[:-1]))
        self._angle = np.arctan2(unit[:, 1], unit[:, 0])

    def project(self, p_L: np.ndarray, s_lo_L: float, s_hi_L) -> Projection:
        """Nearest points of positions ``p_L`` (K, 2) in the arclength window [s_lo, s_hi];
        ``s_hi_L`` is one bound or one per position (K,), each at least ``s_lo_L``."""
        p = np.asarray(p_L, dtype=float).reshape(-1, 2)
        s_hi = np.broadcast_to(np.asarray(s_hi_L, dtype=float), (len(p),))
        seg = np.flatnonzero((self._s0 < s_hi.max()) & (self._s0 + self._len > s_lo_L))
        if len(seg) == 0:
            raise ValueError(f"no part of the path in the window [{s_lo_L}, {s_hi.max()}] L")
        a, u, s0, ln = self._a[seg], self._u[seg], self._s0[seg], self._len[seg]
        rel = p[:, None, :] - a[None, :, :]                             # (K, S, 2)
        t_lo = np.clip(s_lo_L - s0, 0.0, ln)                            # window inside segment
        t_hi = np.clip(s_hi[:, None] - s0[None, :], 0.0, ln)            # (K, S)
        t = np.clip(rel[..., 0] * u[:, 0] + rel[..., 1] * u[:, 1], t_lo, t_hi)
        diff = rel - t[..., None] * u[None, :, :]
        d2 = diff[..., 0] ** 2 + diff[..., 1] ** 2
        # a segment that starts past a position's own bound is not in its window (the first
        # segment of the window always is: it starts before s_lo <= s_hi)
        d2 = np.where(s0[None, :] < np.maximum(s_hi[:, None], s0[0] + _EPS_L), d2, np.inf)
        jj = np.argmin(d2, axis=1)
        rows = np.arange(len(p))
        j = seg[jj]
        tj, r = t[rows, jj], diff[rows, jj]
        return self._linearise(p, j, tj, r)

    def _linearise(self, p: np.ndarray, j: np.ndarray, tj: np.ndarray, r: np.ndarray
                   ) -> Projection:
        """Normals and errors of the nearest points p - r on segments j at offsets tj."""
        uj = self._u[j]
        seg_normal = np.column_stack((-uj[:, 1], uj[:, 0]))             # starboard of the path
        q = p - r
        past = (tj >= self._len[j]) & (j + 1 < len(self._len))
        nxt = np.minimum(j + 1, len(self._len) - 1)
        ell = np.hypot(r[:, 0], r[:, 1])
        q = np.where(past[:, None], q + ell[:, None] * self._u[nxt], q)    # unfolded
        r = p - q
        dist = np.hypot(r[:, 0], r[:, 1])
        at_vertex = ((tj <= 0.0) | (tj >= self._len[j])) & (dist > 1e-6)
        radial = r / np.where(dist > 0.0, dist, 1.0)[:, None]
        normal = np.where(at_vertex[:, None], radial, seg_normal)
        angle = np.where(past, self._angle[nxt], self._angle[j])
        return Projection(q_L=q, normal=normal, error_L=np.einsum("kj,kj->k", normal, r),
                          s_L=self._s0[j] + tj, path_angle_rad=angle)
