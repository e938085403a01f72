"""Vectorised geometry: horizontal point-to-segment distance, segment sampling and points
at fractions of a polyline's arc length (the one resampling the seeding and the search use)."""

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


def cumulative_arc_length(polyline: FloatArray) -> FloatArray:
    """(M,) length of the (M, k) polyline from its first point to each of its points."""
    steps = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    result: FloatArray = np.concatenate([[0.0], np.cumsum(steps)])
    return result


def points_at_arc_length(polyline: FloatArray, arc_m: FloatArray, at_m: FloatArray) -> FloatArray:
    """(n, k) points of the (M, k) polyline at the (n,) distances `at_m` along it, given its
    `cumulative_arc_length` `arc_m` (distances beyond the ends clamp to the end points)."""
    result: FloatArray = np.column_stack(
        [np.interp(at_m, arc_m, polyline[:, axis]) for axis in range(polyline.shape[1])]
    )
    return result
