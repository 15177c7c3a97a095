"""Wheel-over distance of a corner and the ship's steady turning radius (pure core, no rclpy).

A ship that turns on a circle of radius R from one leg onto the next, the two legs meeting at
a waypoint with a heading change theta, leaves the old leg where the arc touches it: a tangent
length R tan(theta / 2) before the waypoint (a circular curve tangent to two straight lines).
Track-control autopilots and route planning call that point the wheel-over point (IEC 62065
track control: the turn is planned on a set radius and the rudder goes over before the
waypoint; bridge practice adds an allowance for the rudder's and the hull's lag). So

    d_wo = R tan(theta / 2) + U t_lag                                   (1)

with U t_lag given as a length ``lag_L`` [L] (the distance run while the rudder moves over at
5 deg/s and the yaw rate builds up; at the design speed U = 1 L per L/U_des, so lag_L equals
t_lag in L/U_des). ``theta`` is |ssa(pi_{k+1} - pi_k)| in [0, pi].

R (:func:`steady_turn_radius_L`) comes from the project's MMG model, not a table: a turning
circle of ``kcs_sim.maneuvers.turning_circle`` at the rudder angle (from u' = 1, the rudder
through its actuator), run to 720 deg of heading change; over the last 360 deg the ship is in
its steady turn and R = U / |r| there (non-dimensional: U = sqrt(u'^2 + v'^2), r' = r L / U_des,
so R comes out in L). The simulation takes a few milliseconds and is cached per (rudder, side).
Steady R of this model at 35 deg: 1.49 L to starboard, 1.37 L to port; at 20 deg 2.27 / 2.03 L
(``python -m kcs_guidance.wheelover`` prints the table). The port turn is the tighter one in
this model (``docs/sim.md``), so a corner's R is taken for its own side.
"""

import argparse
import functools
import math
import sys
from typing import Optional, Sequence

import numpy as np

from kcs_common.angles import ssa
from kcs_sim.maneuvers import turning_circle
from kcs_sim.model import PSI, R, U, V

#: Default lag allowance U t_lag [L]: about 0.2 L, a few seconds at 11.2 m/s (L / U_des is
#: 18.6 s) for the rudder to move over and the yaw rate to build.
DEFAULT_WHEEL_OVER_LAG_L = 0.2
#: The wheel-over distance of a waypoint is capped at this fraction of its leg, so every leg
#: stays active over at least its first fifth (a sharp corner after a short leg would
#: otherwise switch at once and could skip waypoints).
MAX_LEG_FRACTION = 0.8
#: Heading change reached by the turning circle (the last 360 deg are the steady part).
_TURN_END_DEG = 720.0
SIDES = ("starboard", "port")


def wheel_over_distance_L(turn_rad: float, radius_L: float,
                          lag_L: float = DEFAULT_WHEEL_OVER_LAG_L) -> float:
    """d_wo = R tan(|theta| / 2) + lag [L], eq. (1), for a heading change ``turn_rad`` [rad]
    in [-pi, pi] on a turn of radius ``radius_L`` [L]."""
    if not (math.isfinite(turn_rad) and abs(turn_rad) <= math.pi):
        raise ValueError(f"turn_rad must be finite and in [-pi, pi], got {turn_rad!r}")
    if not (math.isfinite(radius_L) and radius_L > 0.0):
        raise ValueError(f"radius_L must be finite and > 0, got {radius_L!r}")
    if not (math.isfinite(lag_L) and lag_L >= 0.0):
        raise ValueError(f"lag_L must be finite and >= 0, got {lag_L!r}")
    return radius_L * math.tan(0.5 * abs(turn_rad)) + lag_L


def check_rudder_deg(rudder_deg: float) -> None:
    """ValueError unless ``rudder_deg`` is in (0, 35] (the model's rudder range)."""
    if not (isinstance(rudder_deg, (int, float)) and math.isfinite(rudder_deg)
            and 0.0 < rudder_deg <= 35.0):
        raise ValueError(f"wheel_over_rudder_deg must be in (0, 35], got {rudder_deg!r}")


@functools.lru_cache(maxsize=64)
def steady_turn_radius_L(rudder_deg: float, side: str = "starboard") -> float:
    """Steady turning radius R = U / |r| [L] of the MMG model at ``rudder_deg`` to ``side``
    (mean over the last 360 deg of a 720 deg turning circle from u' = 1)."""
    check_rudder_deg(rudder_deg)
    tc = turning_circle(side, float(rudder_deg), heading_change_end_deg=_TURN_END_DEG)
    s = tc.states
    turned = np.abs(s[:, PSI] - s[0, PSI])
    steady = s[turned >= turned[-1] - 2.0 * math.pi]
    return float(np.mean(np.hypot(steady[:, U], steady[:, V]) / np.abs(steady[:, R])))


def corner_turns_rad(path_angle_rad: Sequence[float]) -> np.ndarray:
    """Heading change at each waypoint (M,) [rad], ssa(pi_{k+1} - pi_k); 0 at the last one."""
    a = np.asarray(path_angle_rad, dtype=float)
    turn = np.zeros(len(a))
    turn[:-1] = ssa(a[1:] - a[:-1])
    return turn


def switch_distances_L(path_angle_rad: Sequence[float], length_L: Sequence[float],
                       rudder_deg: float, lag_L: float) -> np.ndarray:
    """Wheel-over distance (M,) [L] of every waypoint of a path with segment angles pi_p (M,)
    [rad] and lengths (M,) [L]: eq. (1) with R of the corner's side at ``rudder_deg``
    (a heading change > 0 turns to starboard), capped at MAX_LEG_FRACTION of the leg ending
    there; 0 at the last waypoint (no corner: its circle of acceptance decides)."""
    turn = corner_turns_rad(path_angle_rad)
    out = np.zeros(len(turn))
    for k, theta in enumerate(turn[:-1]):
        radius = steady_turn_radius_L(float(rudder_deg), "starboard" if theta >= 0.0 else "port")
        d = wheel_over_distance_L(float(theta), radius, lag_L)
        out[k] = min(d, MAX_LEG_FRACTION * float(length_L[k]))
    return out


def main(argv: Optional[list[str]] = None) -> int:
    """Print R [L] and the wheel-over distance of 30-150 deg corners per rudder angle."""
    ap = argparse.ArgumentParser(description="Steady turning radius of the KCS model and the "
                                             "wheel-over distance R tan(theta/2) + lag")
    ap.add_argument("--rudder-deg", type=float, nargs="+", default=[10, 15, 20, 25, 30, 35])
    ap.add_argument("--lag-L", type=float, default=DEFAULT_WHEEL_OVER_LAG_L)
    args = ap.parse_args(argv)
    corners = (30, 60, 90, 120, 150)
    try:
        for d in args.rudder_deg:
            check_rudder_deg(d)
        wheel_over_distance_L(0.0, 1.0, args.lag_L)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{'rudder':>7} {'side':>10} {'R [L]':>7} " + " ".join(f"{c:>4}deg" for c in corners))
    for d in args.rudder_deg:
        for side in SIDES:
            r = steady_turn_radius_L(d, side)
            row = " ".join(f"{wheel_over_distance_L(math.radians(c), r, args.lag_L):7.2f}"
                           for c in corners)
            print(f"{d:7.1f} {side:>10} {r:7.3f} {row}")
    print(f"wheel-over distance d_wo = R tan(theta/2) + {args.lag_L:g} L, in L")
    return 0


if __name__ == "__main__":
    sys.exit(main())
