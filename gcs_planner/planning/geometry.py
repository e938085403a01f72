"""Vectorised geometry: horizontal point-to-segment distance and segment sampling."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def point_segment_distance(
    ax: FloatArray,
    ay: FloatArray,
    bx: FloatArray,
    by: FloatArray,
    px: FloatArray,
    py: FloatArray,
) -> FloatArray:
    """Distance in the plane from points p to segments a-b; all inputs broadcast together.

    A zero-length segment is its end point.
    """
    dx = bx - ax
    dy = by - ay
    length2 = dx * dx + dy * dy
    safe = np.where(length2 > 0.0, length2, 1.0)
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / safe, 0.0, 1.0)
    ex = ax + t * dx - px
    ey = ay + t * dy - py
    result: FloatArray = np.sqrt(ex * ex + ey * ey)
    return result


def densify(points: FloatArray, max_step_m: float) -> FloatArray:
    """Insert points so that no segment of the (M, k) polyline is longer than max_step_m
    horizontally (and in 3-D); returns (M', k) including every original point."""
    if points.shape[0] < 2:
        return points.copy()
    steps = np.diff(points, axis=0)
    lengths = np.sqrt((steps[:, :2] ** 2).sum(axis=1))
    if points.shape[1] > 2:
        lengths = np.maximum(lengths, np.sqrt((steps**2).sum(axis=1)))
    counts = np.maximum(np.ceil(lengths / max_step_m).astype(np.intp), 1)
    seg = np.repeat(np.arange(counts.size), counts)
    first = np.cumsum(counts) - counts
    frac = (np.arange(seg.size) - first[seg]) / counts[seg]
    dense = points[seg] + steps[seg] * frac[:, None]
    result: FloatArray = np.vstack([dense, points[-1:]])
    return result
