"""Angle wrapping and saturation helpers (Fossen's ``ssa`` and ``sat``).

All angles in radians. Both functions accept Python floats (returning float) and numpy
arrays (returning a new array).
"""

import math
from typing import Union

import numpy as np

ArrayOrFloat = Union[float, np.ndarray]

_TWO_PI = 2.0 * math.pi


def ssa(angle_rad: ArrayOrFloat) -> ArrayOrFloat:
    """Smallest signed angle: wrap ``angle_rad`` to [-pi, pi) [rad]."""
    if isinstance(angle_rad, (float, int)):
        wrapped = (angle_rad + math.pi) % _TWO_PI - math.pi
        # float rounding can yield exactly +pi (e.g. a tiny negative input); keep [-pi, pi)
        return wrapped - _TWO_PI if wrapped >= math.pi else float(wrapped)
    a = np.asarray(angle_rad, dtype=float)
    wrapped = np.mod(a + math.pi, _TWO_PI) - math.pi
    return np.where(wrapped >= math.pi, wrapped - _TWO_PI, wrapped)


def sat(x: ArrayOrFloat, limit: float) -> ArrayOrFloat:
    """Saturate ``x`` to [-limit, limit]; ``limit`` must be >= 0."""
    if not limit >= 0.0:
        raise ValueError(f"sat: limit must be >= 0, got {limit!r}")
    if isinstance(x, (float, int)):
        return float(min(max(x, -limit), limit))
    return np.clip(np.asarray(x, dtype=float), -limit, limit)


def wind_from_to_rad(from_rad: ArrayOrFloat) -> ArrayOrFloat:
    """Direction a wind blows TO from the direction it comes FROM (NED, rad), in [-pi, pi).

    The one "from" -> "to" conversion: messages and scenarios give the wind where it comes FROM
    (meteorological), the model takes where the air moves TO. Adding pi is its own inverse,
    so the same function turns a "to" back into a "from".
    """
    if isinstance(from_rad, (float, int)):
        return ssa(from_rad + math.pi)
    return ssa(np.asarray(from_rad, dtype=float) + math.pi)
