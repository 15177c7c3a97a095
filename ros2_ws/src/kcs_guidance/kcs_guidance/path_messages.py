"""The path-message handling that every path-following node shares (ILOS, DDPG agent).

``receive_path(msg, make, warn, logger)``: convert a kcs_interfaces/WaypointPath (NED, m) to
start and waypoints [L], build the node's candidate object from them with ``make(start, wp)``
(which validates the path against the node's own switching radii and raises ValueError /
PathError), and either return ``(start, wp, candidate)`` with an info line, or warn that the
path is refused and the previous one kept and return None. No rclpy import: the node passes
its logger and ThrottledWarnings.
"""
from __future__ import annotations

from typing import Any, Callable, Optional, Tuple

import numpy as np

from kcs_common import messages as m
from kcs_common.config_io import quote


def receive_path(msg: Any, make: Callable[[np.ndarray, np.ndarray], Any],
                 warn: Callable[..., None], logger: Any, note: str = ''
                 ) -> Optional[Tuple[np.ndarray, np.ndarray, Any]]:
    """(start_L, waypoints_L, make(start_L, waypoints_L)) for a valid path message, else None
    after a warning naming the path and the problem (the caller keeps its previous path)."""
    name = quote(getattr(msg, 'name', ''), 80)
    try:
        start, wp = m.waypoints_L_from_msg(msg)
        candidate = make(start, wp)
    except ValueError as exc:   # PathError is a ValueError
        warn('path', f"refused path {name}: {exc}; keeping the previous path", 0.0)
        return None
    logger.info(f"path {name} with {len(wp)} waypoints{note}")
    return start, wp, candidate
