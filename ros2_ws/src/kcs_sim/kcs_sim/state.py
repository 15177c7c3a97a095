"""The ship state vector's one shape check (pure core).

The state is ``[u, v, r, x, y, psi, delta]`` non-dimensional (NED, prime-II units), indices
``kcs_sim.model.U .. DELTA``.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from kcs_sim.model import STATE_SIZE


def check_state_nd(state_nd: Any) -> np.ndarray:
    """``state_nd`` as a float array of shape (7,); ``ValueError`` naming the shape otherwise."""
    s = np.asarray(state_nd, dtype=float)
    if s.shape != (STATE_SIZE,):
        raise ValueError(f"state_nd must have shape ({STATE_SIZE},), got {s.shape}")
    return s
