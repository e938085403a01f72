"""The vehicle's recent positions: a bounded ring buffer of what `GLOBAL_POSITION_INT` said."""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class TrackPoint:
    t_s: float  # UNIX time the service received the position, seconds
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float


class TrackBuffer:
    """The last `capacity` positions, oldest first (thread-safe; the oldest are dropped)."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._points: collections.deque[TrackPoint] = collections.deque(maxlen=capacity)
        self._lock = threading.Lock()

    def append(self, point: TrackPoint) -> None:
        with self._lock:
            self._points.append(point)

    def since(self, since_s: float | None = None) -> list[TrackPoint]:
        """The kept points received after `since_s` (UNIX seconds; None: all), oldest first."""
        with self._lock:
            points = list(self._points)
        if since_s is None:
            return points
        return [point for point in points if point.t_s > since_s]

    def __len__(self) -> int:
        with self._lock:
            return len(self._points)
