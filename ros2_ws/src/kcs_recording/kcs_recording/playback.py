"""The replay's schedule: when (monotonic wall seconds) a message of bag time t is due.

Message k is due at ``wall_0 + (t_k - t_0) / rate``. A change of ``rate`` while playing
(`ros2 param set /replay rate 4.0`) re-anchors the schedule at the bag time reached at that
moment, so that the replay neither jumps nor stalls: before the change the old rate holds,
after it the new one. Pure (no rclpy).
"""
from __future__ import annotations

from typing import Optional


class PlaybackClock:
    """Bag time [ns] <-> monotonic wall time [s] at ``rate`` bag seconds per wall second."""

    def __init__(self, rate: float) -> None:
        if not rate > 0.0:
            raise ValueError(f'rate must be > 0, got {rate!r}')
        self.rate = float(rate)
        self._wall0_s: Optional[float] = None
        self._bag0_ns: Optional[int] = None

    def start(self, wall_s: float, bag_ns: int) -> None:
        """Anchor: the message of bag time ``bag_ns`` is due at ``wall_s``."""
        self._wall0_s, self._bag0_ns = float(wall_s), int(bag_ns)

    @property
    def started(self) -> bool:
        return self._wall0_s is not None

    def due_wall_s(self, bag_ns: int) -> float:
        """Wall time [s] at which the message of bag time ``bag_ns`` is due."""
        return self._wall0_s + (int(bag_ns) - self._bag0_ns) * 1e-9 / self.rate

    def bag_ns_at(self, wall_s: float) -> float:
        """The bag time [ns] reached at wall time ``wall_s`` (by the schedule)."""
        return self._bag0_ns + (wall_s - self._wall0_s) * self.rate * 1e9

    def set_rate(self, rate: float, wall_s: float) -> None:
        """New ``rate`` from wall time ``wall_s`` on (re-anchored there; before a start just
        the rate)."""
        if not rate > 0.0:
            raise ValueError(f'rate must be > 0, got {rate!r}')
        if self.started:
            self._bag0_ns = int(round(self.bag_ns_at(wall_s)))
            self._wall0_s = float(wall_s)
        self.rate = float(rate)
