"""Path-following metrics on plain arrays (pure core, vectorised numpy, no rclpy).

One yardstick for every controller, for the in-process runner, training, evaluation and the
comparison of recordings:

* Cross-track error = distance from each sample to the nearest point of the *planned path*,
  the polyline start -> wp_1 -> ... -> wp_M (start = the scenario's start position; for a
  recording, its first sample unless given). It does not depend on any controller's switching
  rule: a controller's error to its own active segment is an internal signal, not this.
* Waypoints reached: in order, the trajectory must come within ``reach_tolerance_L`` (default
  0.5 L, the paper's success region) of each waypoint after it passed the previous one.
* Waypoints passed, benchmark protocol v2 (``docs/benchmark/protocol.md``): the same ordered
  search with a tolerance per waypoint that a feasible turn allows,
  0.5 L + R_min (1/cos(theta/2) - 1) (theta the turn angle at the waypoint), and the
  per-category aggregation and geometric-mean ratio of the protocol's headline.
* Rudder effort on the rudder angle series passed in (the runner passes the actual rudder
  angle delta, what a recording of the ship state holds): mean |delta|, total variation
  sum |delta_{k+1} - delta_k|, RMS of the finite-difference rate.

Samples are taken as uniform in time for the means (the runner's fixed step; resample an
irregular recording first); the rudder rate uses the actual time differences.
Inputs: time in seconds (full scale), positions in ship lengths L (NED), rudder in rad.
"""

import math
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from kcs_guidance.paths import polyline_L
from kcs_common.angles import ssa
from kcs_sim.constants import L_M

#: Default reach tolerance of the metrics [L]: the paper's success region (Sec. 4.4).
REACH_TOLERANCE_L = 0.5
#: Turning radius of the protocol v2 pass rule [L]: the model's steady 35 deg turn has a radius
#: of 1.49 L to starboard and 1.37 L to port (``kcs_sim.maneuvers.turning_circle``), rounded up.
R_MIN_L = 1.5
_CHUNK = 16384  # rows per block of the (T, S) distance computation


def _nearest_segments(p: np.ndarray, v: np.ndarray):
    """Per chunk of points: (first row, distance, owning segment index, cross product).

    The nearest point of the polyline ``v`` (V >= 2, (V, 2)) to each point of ``p`` (T, 2);
    the cross product d x (p - a) of the owning segment is > 0 to port, < 0 to starboard.
    """
    a = v[:-1]                                   # (S, 2) segment starts
    d = v[1:] - a                                # (S, 2) segment vectors
    len2 = np.einsum("ij,ij->i", d, d)
    len2 = np.where(len2 > 0.0, len2, 1.0)       # a zero-length segment degenerates to a point
    for i0 in range(0, len(p), _CHUNK):
        rel = p[i0:i0 + _CHUNK, None, :] - a[None, :, :]           # (t, S, 2)
        t = np.clip(np.einsum("tsj,sj->ts", rel, d) / len2, 0.0, 1.0)
        diff = rel - t[..., None] * d[None, :, :]
        dist2 = np.einsum("tsj,tsj->ts", diff, diff)
        j = np.argmin(dist2, axis=1)
        rows = np.arange(len(j))
        cross = d[j, 0] * rel[rows, j, 1] - d[j, 1] * rel[rows, j, 0]
        yield i0, np.sqrt(dist2[rows, j]), j, cross


def path_cross_track_error_L(xy_L: np.ndarray, polyline_vertices_L: np.ndarray,
                             signed: bool = False) -> np.ndarray:
    """Distance (T,) [L] from each point of ``xy_L`` (T, 2) to the polyline through the vertices.

    ``polyline_vertices_L`` (V, 2): the planned path including its start vertex (see
    ``paths.polyline_L``); V = 1 gives the distance to that point. With ``signed`` the value is
    positive when the point is to starboard (right) of the segment owning the nearest point.
    """
    p = np.asarray(xy_L, dtype=float).reshape(-1, 2)
    v = np.asarray(polyline_vertices_L, dtype=float).reshape(-1, 2)
    if len(v) == 0:
        raise ValueError("polyline needs at least one vertex")
    if len(v) == 1:
        return np.hypot(p[:, 0] - v[0, 0], p[:, 1] - v[0, 1])
    out = np.empty(len(p))
    for i0, dist, _, cross in _nearest_segments(p, v):
        if signed:
            dist = np.where(cross < 0.0, -dist, dist)
        out[i0:i0 + len(dist)] = dist
    return out


def path_heading_error_rad(xy_L: np.ndarray, heading_rad: np.ndarray,
                           polyline_vertices_L: np.ndarray) -> np.ndarray:
    """Heading relative to the planned path (T,) [rad]: ssa(psi - chi_p) of the segment owning
    the nearest point (chi_p = atan2(dy, dx), NED); > 0: heading to starboard of the path.

    The same for every controller (it needs no desired heading); V >= 2 vertices.
    """
    p = np.asarray(xy_L, dtype=float).reshape(-1, 2)
    psi = np.asarray(heading_rad, dtype=float).reshape(-1)
    v = np.asarray(polyline_vertices_L, dtype=float).reshape(-1, 2)
    if len(v) < 2 or len(psi) != len(p):
        raise ValueError("need >= 2 polyline vertices and one heading per point")
    d = v[1:] - v[:-1]
    chi = np.arctan2(d[:, 1], d[:, 0])
    out = np.empty(len(p))
    for i0, _, j, _ in _nearest_segments(p, v):
        out[i0:i0 + len(j)] = psi[i0:i0 + len(j)] - chi[j]
    return ssa(out)


def waypoints_reached(xy_L: np.ndarray, waypoints_L: np.ndarray,
                      tolerance_L: Union[float, np.ndarray] = REACH_TOLERANCE_L
                      ) -> Tuple[int, int]:
    """Count waypoints reached in order: (count, sample index of the last waypoint or -1).

    Waypoints are taken in order, each searched from the sample where the previous one was
    passed: waypoint j is reached at the first such sample within ``tolerance_L`` [L] of it
    (one value for all, or one per waypoint (M,));
    a missed waypoint is passed at its closest approach (so one miss does not stop the count).
    The second value is the sample index at which the *last* waypoint was reached, -1 if not.
    """
    p = np.asarray(xy_L, dtype=float).reshape(-1, 2)
    wp = np.asarray(waypoints_L, dtype=float).reshape(-1, 2)
    tol = np.broadcast_to(np.asarray(tolerance_L, dtype=float), (len(wp),))
    idx, count, last = 0, 0, -1
    for j, w in enumerate(wp):
        dist = np.hypot(p[idx:, 0] - w[0], p[idx:, 1] - w[1])
        near = dist <= tol[j]
        if near.any():
            idx += int(np.argmax(near))
            count += 1
            if j == len(wp) - 1:
                last = idx
        else:
            idx += int(np.argmin(dist))
    return count, last


def turn_angles_rad(polyline_vertices_L: np.ndarray) -> np.ndarray:
    """Turn angle theta [rad] in [0, pi] at each vertex after the first (V-1,): the angle
    between the leg into it and the leg out of it; 0 at the last vertex (no leg out) and
    where a leg has zero length."""
    v = np.asarray(polyline_vertices_L, dtype=float).reshape(-1, 2)
    if len(v) < 2:
        raise ValueError("polyline needs at least 2 vertices")
    d = np.diff(v, axis=0)
    d_in, d_out = d[:-1], d[1:]
    cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
    dot = np.einsum("ij,ij->i", d_in, d_out)
    return np.append(np.arctan2(np.abs(cross), dot), 0.0)


def feasible_pass_distance_L(turn_rad: Union[float, np.ndarray], r_min_L: float = R_MIN_L,
                             base_L: float = REACH_TOLERANCE_L) -> np.ndarray:
    """Protocol v2 tolerance at a waypoint [L]: ``base_L + r_min_L (1/cos(theta/2) - 1)``.

    R (1/cos(theta/2) - 1) is the distance from the vertex of a corner turning by theta to the
    middle of the arc of radius R tangent to both legs (it starts R tan(theta/2) before the
    vertex): 0.62 L for 90 deg and 4.30 L for 150 deg at R = 1.5 L; it grows without bound as
    theta nears 180 deg (a reversal on the spot). ``theta`` [rad] in [0, pi].
    """
    th = np.asarray(turn_rad, dtype=float)
    if not (np.isfinite(th).all() and (th >= 0.0).all() and (th <= math.pi).all()):
        raise ValueError(f"turn_rad must lie in [0, pi], got {turn_rad!r}")
    if not (math.isfinite(r_min_L) and r_min_L >= 0.0 and math.isfinite(base_L)
            and base_L >= 0.0):
        raise ValueError(f"r_min_L and base_L must be finite and >= 0, got {r_min_L!r}, "
                         f"{base_L!r}")
    with np.errstate(divide="ignore"):
        return base_L + r_min_L * (1.0 / np.cos(0.5 * th) - 1.0)


def completion_v2(xy_L: np.ndarray, waypoints_L: np.ndarray, start_xy_L: Sequence[float],
                  r_min_L: float = R_MIN_L) -> Dict[str, Any]:
    """Protocol v2 completion of one track (T, 2) [L] on the path start -> waypoints (M, 2).

    Waypoints are searched in order (``waypoints_reached``), waypoint j counting as passed
    within ``feasible_pass_distance_L`` of its turn angle; the last one (no turn) within
    0.5 L: the ship reaches the end. Returns ``waypoints_passed_v2``, ``completed_v2`` (all
    passed) and ``pass_distance_L`` (M,) as a list.
    """
    wp = np.asarray(waypoints_L, dtype=float).reshape(-1, 2)
    if len(wp) < 1 or not np.isfinite(wp).all():
        raise ValueError("waypoints_L must hold at least one finite (x_L, y_L) row")
    tol = feasible_pass_distance_L(turn_angles_rad(polyline_L(start_xy_L, wp)), r_min_L)
    passed, _ = waypoints_reached(xy_L, wp, tol)
    return {"waypoints_passed_v2": int(passed), "completed_v2": bool(passed == len(wp)),
            "pass_distance_L": [float(x) for x in tol]}


def category_means(rows: Sequence[Mapping[str, Any]], categories: Sequence[str],
                   keys: Sequence[str], count_keys: Sequence[str] = ()
                   ) -> Dict[str, Dict[str, float]]:
    """Per category (in order of first appearance): the mean of each of ``keys`` over its
    rows, the number of rows whose ``count_keys`` are true, and ``n_paths``.

    ``rows[i]`` belongs to ``categories[i]`` (the same length)."""
    if len(rows) != len(categories):
        raise ValueError(f"{len(rows)} rows but {len(categories)} categories")
    out: Dict[str, Dict[str, float]] = {}
    for cat in dict.fromkeys(categories):
        mine = [r for r, c in zip(rows, categories) if c == cat]
        entry: Dict[str, float] = {k: float(np.mean([float(r[k]) for r in mine])) for k in keys}
        entry.update({k: int(sum(bool(r.get(k)) for r in mine)) for k in count_keys})
        entry["n_paths"] = len(mine)
        out[cat] = entry
    return out


def category_ratios(values: Mapping[str, float], reference: Mapping[str, float]
                    ) -> Dict[str, float]:
    """values[c] / reference[c] per category c of ``reference`` (both > 0 and finite)."""
    missing = [c for c in reference if c not in values]
    if missing or not reference:
        raise ValueError(f"categories missing from the values: {missing or 'no categories'}")
    out = {}
    for c, ref in reference.items():
        v = float(values[c])
        if not (math.isfinite(v) and math.isfinite(ref) and v > 0.0 and ref > 0.0):
            raise ValueError(f"category {c!r}: ratio of {v!r} to {ref!r} needs both finite "
                             "and > 0")
        out[c] = v / float(ref)
    return out


def geometric_mean_ratio(values: Mapping[str, float], reference: Mapping[str, float]) -> float:
    """Geometric mean over the categories of values[c] / reference[c]: exp(mean(log ratio)).

    Each category weighs the same whatever its number of paths or its scale of error."""
    r = category_ratios(values, reference)
    return float(math.exp(np.mean([math.log(x) for x in r.values()])))


def _check_series(time_s: Any, x_L: Any, y_L: Any, rudder_rad: Any) -> Tuple[np.ndarray, ...]:
    arrays = [np.asarray(a, dtype=float).reshape(-1) for a in (time_s, x_L, y_L, rudder_rad)]
    n = len(arrays[0])
    names = ("time_s", "x_L", "y_L", "rudder_rad")
    for name, a in zip(names, arrays):
        if len(a) != n:
            raise ValueError(f"{name} has {len(a)} samples, time_s has {n}")
        if not np.isfinite(a).all():
            raise ValueError(f"{name} holds non-finite values")
    if n < 2:
        raise ValueError(f"need at least 2 samples, got {n}")
    if not (np.diff(arrays[0]) > 0.0).all():
        raise ValueError("time_s must be strictly increasing")
    return tuple(arrays)


def compute_metrics(time_s: np.ndarray, x_L: np.ndarray, y_L: np.ndarray,
                    rudder_rad: np.ndarray, waypoints_L: np.ndarray,
                    start_xy_L: Optional[Sequence[float]] = None,
                    reach_tolerance_L: float = REACH_TOLERANCE_L,
                    cte_L: Optional[np.ndarray] = None) -> Dict[str, Any]:
    """Metrics of one run from plain arrays of T samples.

    ``cte_L`` (T,): the caller's distance to the polyline, when it has computed it already
    (the comparison draws it too); else computed here with `path_cross_track_error_L`.

    time_s [s], x_L / y_L [L, NED], rudder_rad [rad] (T,); waypoints_L (M, 2) [L]; the
    polyline starts at ``start_xy_L`` (default: the first sample). Returns floats/ints:
    ``rms_cte_L, max_cte_L, rms_cte_m, max_cte_m, mean_abs_rudder_deg, max_abs_rudder_deg,
    rudder_tv_deg, rudder_rate_rms_deg_s, time_s`` (duration), ``time_to_last_waypoint_s``
    (NaN when not reached), ``waypoints_reached, n_waypoints, completed, n_samples``.
    """
    t, x, y, delta = _check_series(time_s, x_L, y_L, rudder_rad)
    wp = np.asarray(waypoints_L, dtype=float).reshape(-1, 2)
    if len(wp) < 1 or not np.isfinite(wp).all():
        raise ValueError("waypoints_L must hold at least one finite (x_L, y_L) row")
    start = (x[0], y[0]) if start_xy_L is None else start_xy_L
    xy = np.column_stack((x, y))
    cte = path_cross_track_error_L(xy, polyline_L(start, wp)) if cte_L is None \
        else np.asarray(cte_L, dtype=float).reshape(len(t))
    rms_cte = float(np.sqrt(np.mean(cte * cte)))
    max_cte = float(np.max(cte))
    d_delta = np.diff(delta)
    rate = d_delta / np.diff(t)
    reached, idx_last = waypoints_reached(xy, wp, reach_tolerance_L)
    completed = reached == len(wp)   # then idx_last >= 0
    return {
        "rms_cte_L": rms_cte,
        "max_cte_L": max_cte,
        "rms_cte_m": rms_cte * L_M,
        "max_cte_m": max_cte * L_M,
        "mean_abs_rudder_deg": math.degrees(float(np.mean(np.abs(delta)))),
        "max_abs_rudder_deg": math.degrees(float(np.max(np.abs(delta)))),
        "rudder_tv_deg": math.degrees(float(np.sum(np.abs(d_delta)))),
        "rudder_rate_rms_deg_s": math.degrees(float(np.sqrt(np.mean(rate * rate)))),
        "time_s": float(t[-1] - t[0]),
        "time_to_last_waypoint_s": float(t[idx_last] - t[0]) if completed else math.nan,
        "waypoints_reached": int(reached),
        "n_waypoints": int(len(wp)),
        "completed": bool(completed),
        "n_samples": int(len(t)),
    }
