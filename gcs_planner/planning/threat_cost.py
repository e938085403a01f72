"""The threat term F2 and the collision depth for a whole swarm of polylines.

For every segment j of every path and every threat k: d = horizontal distance from the threat's
axis to the segment; danger cost `clip((R_k + D + S) - d, 0, S)`, collision depth
`max((R_k + D) - d, 0)`; a segment with both ends at or above `top_k + D` is clear of threat k.

Two evaluations with the same result: `dense` computes every (threat, segment) pair in one pass
over (K, P * S) arrays; `culled` first keeps the (threat, chunk) pairs whose danger disc meets
the bounding box of a chunk of a few consecutive segments, and computes only their segments.
`threat_terms` picks the culled one when it saves work (many threats, a swarm that has
gathered).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

WorkArray = NDArray[Any]  # float32 or float64
FloatArray = NDArray[np.float64]
_CULL_MIN_THREATS = 40  # measured crossover: below this, dense is faster
_CULL_MAX_SHARE = 0.12  # above this share of (threat, chunk) pairs, dense is cheaper
_CHUNK = 3  # segments per culling chunk


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class ThreatArrays:
    """Threats in the working dtype: centres, danger radii R + D + S, clear-above altitudes."""

    x_m: WorkArray
    y_m: WorkArray
    danger_radius_m: WorkArray
    clear_above_m: WorkArray | None  # None when no threat has a top
    margin_m: float  # S

    @property
    def count(self) -> int:
        return int(self.x_m.size)


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class Segments:
    """(P, S) segments of P polylines: start points, steps, 1 / horizontal length squared."""

    x0: WorkArray
    y0: WorkArray
    dx: WorkArray
    dy: WorkArray
    inverse_length2: WorkArray
    low_z: WorkArray | None  # min altitude of the two ends, when threats have tops

    @classmethod
    def of(
        cls,
        x: WorkArray,
        y: WorkArray,
        z: WorkArray,
        with_tops: bool,
        steps: tuple[WorkArray, WorkArray, WorkArray] | None = None,
    ) -> Segments:
        """Segments of (P, M) polylines; `steps` = (dx, dy, dx^2 + dy^2) when already known."""
        if steps is None:
            dx, dy = np.diff(x, axis=1), np.diff(y, axis=1)
            length2 = dx * dx + dy * dy
        else:
            dx, dy, length2 = steps
        inverse = 1.0 / np.where(length2 > 0.0, length2, 1.0)
        low = np.minimum(z[:, :-1], z[:, 1:]) if with_tops else None
        return cls(x[:, :-1], y[:, :-1], dx, dy, inverse, low)


def _per_path(values: WorkArray, count: int) -> FloatArray:
    result: FloatArray = values.reshape(-1, count, values.shape[-1]).sum(axis=0).sum(axis=1)
    return result.astype(np.float64)


def _distance_to_segment(
    rx: WorkArray, ry: WorkArray, sdx: WorkArray, sdy: WorkArray, inverse_length2: WorkArray
) -> WorkArray:
    """Horizontal distance from a point to a segment, computed in place in `rx` (which it
    returns; `ry` is overwritten too). `rx, ry`: the point relative to the segment start;
    `sdx, sdy`: the segment; `inverse_length2`: 1 / |segment|^2 (1 for zero-length ones)."""
    t = rx * sdx
    t += ry * sdy
    t *= inverse_length2
    np.clip(t, 0.0, 1.0, out=t)
    rx -= t * sdx
    ry -= t * sdy
    rx *= rx
    ry *= ry
    rx += ry
    return np.sqrt(rx, out=rx)


def dense(threats: ThreatArrays, segments: Segments) -> tuple[FloatArray, FloatArray]:
    """(danger cost, collision depth), each (P,), from every (threat, segment) pair."""
    count, width = segments.dx.shape
    ax = np.ascontiguousarray(segments.x0).reshape(-1)
    ay = np.ascontiguousarray(segments.y0).reshape(-1)
    sdx, sdy = segments.dx.reshape(-1), segments.dy.reshape(-1)
    rx = threats.x_m[:, None] - ax  # (K, P*S): threat centre relative to the segment start
    ry = threats.y_m[:, None] - ay
    d = _distance_to_segment(rx, ry, sdx, sdy, segments.inverse_length2.reshape(-1))
    depth = np.subtract(threats.danger_radius_m[:, None], d, out=d)  # (R + D + S) - d
    if threats.clear_above_m is not None and segments.low_z is not None:
        depth *= segments.low_z.reshape(-1) < threats.clear_above_m[:, None]
    margin = depth.dtype.type(threats.margin_m)
    per_pair = depth.reshape(-1, width)
    danger = _per_path(np.clip(per_pair, 0.0, margin), count)
    per_pair -= margin
    collision = _per_path(np.maximum(per_pair, 0.0, out=per_pair), count)
    return danger, collision


def _near_chunks(
    threats: ThreatArrays, segments: Segments
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(threat, chunk) index pairs whose danger disc meets the chunk's bounding box; a chunk
    is `_CHUNK` consecutive segments of one path (chunk index = path * chunks + i)."""
    count, width = segments.dx.shape
    chunks = -(-width // _CHUNK)
    pad = ((0, 0), (0, chunks * _CHUNK - width))
    x1, y1 = segments.x0 + segments.dx, segments.y0 + segments.dy
    bounds = []
    for low, high in ((segments.x0, x1), (segments.y0, y1)):
        lo = np.pad(np.minimum(low, high), pad, mode="edge").reshape(count, chunks, _CHUNK)
        hi = np.pad(np.maximum(low, high), pad, mode="edge").reshape(count, chunks, _CHUNK)
        bounds.append((lo.min(axis=2).reshape(-1), hi.max(axis=2).reshape(-1)))
    (x_low, x_high), (y_low, y_high) = bounds
    reach = threats.danger_radius_m[:, None]
    tx, ty = threats.x_m[:, None], threats.y_m[:, None]
    near = (tx + reach > x_low) & (tx - reach < x_high)
    near &= (ty + reach > y_low) & (ty - reach < y_high)
    k_idx, chunk_idx = np.nonzero(near)
    return k_idx, chunk_idx


def culled(
    threats: ThreatArrays,
    segments: Segments,
    pairs: tuple[NDArray[np.intp], NDArray[np.intp]] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The same as `dense`, computing only the segments of the (threat, chunk) pairs near."""
    count, width = segments.dx.shape
    k_idx, chunk_idx = pairs if pairs is not None else _near_chunks(threats, segments)
    if k_idx.size == 0:
        return np.zeros(count), np.zeros(count)
    chunks = -(-width // _CHUNK)
    path_of_chunk = chunk_idx // chunks
    in_path = ((chunk_idx % chunks) * _CHUNK)[:, None] + np.arange(_CHUNK)  # (M, chunk)
    valid = (in_path < width).reshape(-1)
    seg = (path_of_chunk[:, None] * width + in_path).reshape(-1)[valid]
    kk = np.repeat(k_idx, _CHUNK)[valid]
    path = np.repeat(path_of_chunk, _CHUNK)[valid]
    sdx, sdy = segments.dx.reshape(-1)[seg], segments.dy.reshape(-1)[seg]
    rx = threats.x_m[kk] - segments.x0.reshape(-1)[seg]
    ry = threats.y_m[kk] - segments.y0.reshape(-1)[seg]
    d = _distance_to_segment(rx, ry, sdx, sdy, segments.inverse_length2.reshape(-1)[seg])
    depth = threats.danger_radius_m[kk] - d
    if threats.clear_above_m is not None and segments.low_z is not None:
        depth *= segments.low_z.reshape(-1)[seg] < threats.clear_above_m[kk]
    margin = depth.dtype.type(threats.margin_m)
    danger = np.bincount(path, weights=np.clip(depth, 0.0, margin), minlength=count)
    depth -= margin
    collision = np.bincount(path, weights=np.maximum(depth, 0.0), minlength=count)
    return danger.astype(np.float64), collision.astype(np.float64)


def threat_terms(threats: ThreatArrays, segments: Segments) -> tuple[FloatArray, FloatArray]:
    """(danger cost, collision depth), each (P,), by the cheaper of `dense` and `culled`."""
    count = segments.dx.shape[0]
    if threats.count == 0:
        return np.zeros(count), np.zeros(count)
    if threats.count < _CULL_MIN_THREATS:
        return dense(threats, segments)
    pairs = _near_chunks(threats, segments)
    chunks = -(-segments.dx.shape[1] // _CHUNK)
    if pairs[0].size > _CULL_MAX_SHARE * threats.count * count * chunks:
        return dense(threats, segments)
    return culled(threats, segments, pairs)
