"""Polyline geometry for the path -> mission simplification (pure numpy, 3-D metres).

Array shapes: points `(N, 3)`, polylines `(K, 3)` with K >= 1, distances `(N,)`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
_CHUNK = 256  # points per block in the (N, K) distance matrix


def point_segment_distance(points: FloatArray, start: FloatArray, end: FloatArray) -> FloatArray:
    """Distance of each point `(N, 3)` to the segment start-end `(3,)`; `(N,)`."""
    direction = end - start
    length_sq = float(direction @ direction)
    offsets = points - start
    if length_sq == 0.0:
        return np.asarray(np.linalg.norm(offsets, axis=1), dtype=np.float64)
    t = np.clip(offsets @ direction / length_sq, 0.0, 1.0)
    return np.asarray(np.linalg.norm(offsets - t[:, None] * direction, axis=1), dtype=np.float64)


def points_to_polyline_distance(points: FloatArray, polyline: FloatArray) -> FloatArray:
    """Distance of each point `(N, 3)` to the nearest point of a polyline `(K, 3)`; `(N,)`."""
    if len(polyline) == 1:
        return np.asarray(np.linalg.norm(points - polyline[0], axis=1), dtype=np.float64)
    starts = polyline[:-1]  # (S, 3)
    directions = polyline[1:] - starts
    length_sq = np.einsum("sd,sd->s", directions, directions)
    safe = np.where(length_sq > 0.0, length_sq, 1.0)
    result = np.empty(len(points))
    for first in range(0, len(points), _CHUNK):
        block = points[first : first + _CHUNK]  # (B, 3)
        offsets = block[:, None, :] - starts[None, :, :]  # (B, S, 3)
        t = np.einsum("bsd,sd->bs", offsets, directions) / safe
        t = np.clip(np.where(length_sq > 0.0, t, 0.0), 0.0, 1.0)
        nearest = offsets - t[:, :, None] * directions[None, :, :]
        result[first : first + len(block)] = np.sqrt(
            np.einsum("bsd,bsd->bs", nearest, nearest).min(axis=1)
        )
    return result


def path_length_m(polyline: FloatArray) -> float:
    """Length of a polyline `(K, 3)` in metres."""
    return float(np.linalg.norm(np.diff(polyline, axis=0), axis=1).sum())
