"""The ship state vector: its layout and its one shape check (pure core).

The state is ``[u, v, r, x, y, psi, delta]`` non-dimensional (prime-II units, see
:mod:`kcs_common.units`), position and heading in NED (x north, y east, heading clockwise
from north). Every package reads the layout from here; the model (:mod:`kcs_sim.model`)
re-exports it.
"""
from __future__ import annotations

from typing import Any

import numpy as np

U, V, R, X, Y, PSI, DELTA = range(7)
STATE_SIZE = 7
STATE_NAMES = ("u_nd", "v_nd", "r_nd", "x_L", "y_L", "psi_rad", "delta_rad")
STATE_SI_NAMES = ("u_mps", "v_mps", "r_radps", "x_m", "y_m", "psi_rad", "delta_rad")


def check_state_nd(state_nd: Any) -> np.ndarray:
    """``state_nd`` as a float array of shape (7,); ``ValueError`` naming the shape otherwise."""
    s = np.asarray(state_nd, dtype=float)
    if s.shape != (STATE_SIZE,):
        raise ValueError(f"state_nd must have shape ({STATE_SIZE},), got {s.shape}")
    return s
