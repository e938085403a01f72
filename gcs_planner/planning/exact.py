"""Exact extremes along straight 3-D segments: AGL over bilinear terrain, threat clearance.

Along a segment p(t) = a + t (b - a), t in [0, 1], the bilinear terrain is a quadratic in t
inside each grid cell (and, where the segment leaves the grid, in each clamped strip), so the
AGL z(t) - h(t) is a piecewise quadratic whose pieces end where the segment crosses a grid line.
Its extremes are at piece ends or at a piece's vertex: closed form, no sampling. Every segment's
pieces are laid out in one flat array, so the cost is linear in the number of cells crossed with
no Python loop per cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.terrain import Terrain

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)  # holds arrays
class AglExtremes:
    """Per segment, shape (S,): the lowest and highest AGL (m) on the segment and the segment
    parameters t in [0, 1] where they occur (the point is a + t (b - a))."""

    min_agl_m: FloatArray
    max_agl_m: FloatArray
    t_min: FloatArray
    t_max: FloatArray


def agl_extremes(terrain: Terrain, a: FloatArray, b: FloatArray) -> AglExtremes:
    """Exact AGL extremes of the (S, 3) [x_m, y_m, alt_amsl_m] segments a[s]-b[s]; heights
    are clamped at the grid edge like `Terrain.height_at`."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 3)
    n_segments = a.shape[0]
    if n_segments == 0:
        empty = np.zeros(0)
        return AglExtremes(empty, empty.copy(), empty.copy(), empty.copy())
    col_a, row_a = a[:, 0] / terrain.cell_x_m, a[:, 1] / terrain.cell_y_m
    d_col = (b[:, 0] - a[:, 0]) / terrain.cell_x_m
    d_row = (b[:, 1] - a[:, 1]) / terrain.cell_y_m
    seg, t_start, t_end = _pieces(col_a, d_col, terrain.cols, row_a, d_row, terrain.rows)
    t_mid = 0.5 * (t_start + t_end)
    quadratic, linear, value_mid = _agl_polynomials(
        terrain, a[seg], b[seg] - a[seg], col_a[seg], d_col[seg], row_a[seg], d_row[seg], t_mid
    )
    u_low, u_high = t_start - t_mid, t_end - t_mid
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # clipped just below
        u_vertex = np.where(quadratic != 0.0, -linear / (2.0 * quadratic), 0.0)
    u_vertex = np.clip(u_vertex, u_low, u_high)
    candidates_u = np.stack([u_low, u_high, u_vertex], axis=1)  # (P, 3)
    candidates = value_mid[:, None] + candidates_u * (
        linear[:, None] + candidates_u * quadratic[:, None]
    )
    candidates_t = candidates_u + t_mid[:, None]
    low_pick = np.argmin(candidates, axis=1)
    high_pick = np.argmax(candidates, axis=1)
    rows = np.arange(seg.size)
    piece_min, piece_t_min = candidates[rows, low_pick], candidates_t[rows, low_pick]
    piece_max, piece_t_max = candidates[rows, high_pick], candidates_t[rows, high_pick]
    first = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])  # pieces are grouped by segment
    min_agl = np.minimum.reduceat(piece_min, first)
    max_agl = np.maximum.reduceat(piece_max, first)
    return AglExtremes(
        min_agl_m=min_agl,
        max_agl_m=max_agl,
        t_min=_first_where(piece_min == min_agl[seg], seg, piece_t_min, n_segments),
        t_max=_first_where(piece_max == max_agl[seg], seg, piece_t_max, n_segments),
    )


def segment_agl_extremes(
    terrain: Terrain, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(min_agl_m, max_agl_m), each (S,), of the (S, 3) segments a[s]-b[s]; exact for the
    bilinear terrain. `agl_extremes` also gives where they occur."""
    extremes = agl_extremes(terrain, a, b)
    return extremes.min_agl_m, extremes.max_agl_m


def segment_threat_clearance(
    a: FloatArray,
    b: FloatArray,
    threat_x_m: FloatArray,
    threat_y_m: FloatArray,
    collision_radius_m: FloatArray,
    clear_above_m: FloatArray,
) -> FloatArray:
    """(S, K): the smallest horizontal distance from the part of segment s below
    clear_above_m[k] (altitude linear along the segment) to threat k's axis, minus
    collision_radius_m[k]; +inf where the whole segment is at or above clear_above_m[k].

    a, b: (S, 3) [x_m, y_m, alt_amsl_m]; the threat arrays: (K,), clear_above_m +inf for a
    threat of unbounded height."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 3)
    ax, ay, az = (a[:, i, None] for i in range(3))  # (S, 1)
    dx, dy, dz = ((b[:, i] - a[:, i])[:, None] for i in range(3))
    threat_x = np.asarray(threat_x_m, dtype=np.float64)[None, :]
    threat_y = np.asarray(threat_y_m, dtype=np.float64)[None, :]
    ceiling = np.asarray(clear_above_m, dtype=np.float64)[None, :]
    t_low, t_high = _below_interval(az, dz, ceiling)
    length2 = dx * dx + dy * dy
    safe_length2 = np.where(length2 > 0.0, length2, 1.0)
    t_closest = ((threat_x - ax) * dx + (threat_y - ay) * dy) / safe_length2
    t_closest = np.clip(t_closest, t_low, t_high)
    distance = np.hypot(ax + t_closest * dx - threat_x, ay + t_closest * dy - threat_y)
    all_above = np.minimum(az, az + dz) >= ceiling
    clearance: FloatArray = np.where(
        all_above, np.inf, distance - np.asarray(collision_radius_m, dtype=np.float64)[None, :]
    )
    return clearance


def _below_interval(
    az: FloatArray, dz: FloatArray, ceiling: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The t-range in [0, 1] of a segment below `ceiling` (broadcast (S, K)); where the whole
    segment is at or above it the range is meaningless and masked by the caller."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # clipped below
        t_cross = (ceiling - az) / np.where(dz != 0.0, dz, 1.0)
    climbing, descending = dz > 0.0, dz < 0.0
    t_low = np.where(descending, np.clip(t_cross, 0.0, 1.0), 0.0)
    t_high = np.where(climbing, np.clip(t_cross, 0.0, 1.0), 1.0)
    t_low = np.where(np.isnan(t_low), 0.0, t_low)
    t_high = np.where(np.isnan(t_high), 1.0, t_high)
    return t_low, t_high


def _crossings(start: FloatArray, delta: FloatArray, size: int) -> tuple[IntArray, FloatArray]:
    """Per segment, how many grid lines 0..size-1 the index start + t delta crosses for t in
    [0, 1], and the first line index (the lines are consecutive integers)."""
    low = np.maximum(np.minimum(start, start + delta), 0.0)
    high = np.minimum(np.maximum(start, start + delta), size - 1.0)
    first = np.ceil(low)
    count = np.where(delta != 0.0, np.floor(high) - first + 1.0, 0.0)
    return np.maximum(count, 0.0).astype(np.intp), first


def _pieces(
    col_a: FloatArray, d_col: FloatArray, cols: int, row_a: FloatArray, d_row: FloatArray, rows: int
) -> tuple[IntArray, FloatArray, FloatArray]:
    """The pieces of every segment between consecutive breakpoints (t = 0, t = 1 and each
    grid-line crossing), grouped by segment and ordered along it: (segment, t_start, t_end),
    each (P,)."""
    n_segments = col_a.size
    col_count, col_first = _crossings(col_a, d_col, cols)
    row_count, row_first = _crossings(row_a, d_row, rows)
    segment_ids = np.arange(n_segments)
    col_seg = np.repeat(segment_ids, col_count)
    row_seg = np.repeat(segment_ids, row_count)
    col_line = col_first[col_seg] + _ranks(col_count)
    row_line = row_first[row_seg] + _ranks(row_count)
    seg = np.concatenate([segment_ids, segment_ids, col_seg, row_seg])
    t = np.concatenate(
        [
            np.zeros(n_segments),
            np.ones(n_segments),
            (col_line - col_a[col_seg]) / d_col[col_seg] if col_seg.size else np.zeros(0),
            (row_line - row_a[row_seg]) / d_row[row_seg] if row_seg.size else np.zeros(0),
        ]
    )
    t = np.clip(t, 0.0, 1.0)
    order = np.lexsort((t, seg))
    seg, t = seg[order], t[order]
    same = seg[1:] == seg[:-1]  # consecutive breakpoints of one segment bound a piece
    return seg[:-1][same], t[:-1][same], t[1:][same]


def _ranks(counts: IntArray) -> FloatArray:
    """0, 1, ..., counts[i] - 1 for each i, concatenated."""
    total = int(counts.sum())
    starts = np.cumsum(counts) - counts
    ranks: FloatArray = (np.arange(total) - np.repeat(starts, counts)).astype(np.float64)
    return ranks


def _agl_polynomials(
    terrain: Terrain,
    a: FloatArray,
    delta: FloatArray,
    col_a: FloatArray,
    d_col: FloatArray,
    row_a: FloatArray,
    d_row: FloatArray,
    t_mid: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each piece's AGL as q u^2 + l u + v in u = t - t_mid, with its cell taken at t_mid:
    (q, l, v), each (P,)."""
    cols, rows = terrain.cols, terrain.rows
    col_raw = col_a + t_mid * d_col
    row_raw = row_a + t_mid * d_row
    col = np.clip(col_raw, 0.0, cols - 1.0)
    row_s = np.clip(row_raw, 0.0, rows - 1.0)
    c0 = np.minimum(col.astype(np.intp), cols - 2)
    s0 = np.minimum(row_s.astype(np.intp), rows - 2)
    fx, fy = col - c0, row_s - s0
    # Where the segment is beyond the grid edge the clamped index does not move along it.
    dfx = np.where(col_raw == col, d_col, 0.0)
    dfy = np.where(row_raw == row_s, d_row, 0.0)
    flat = terrain.elevation_m.reshape(-1)
    south = (rows - 1 - s0) * cols + c0
    north = south - cols
    z00, z10 = flat[south], flat[south + 1]
    z01, z11 = flat[north], flat[north + 1]
    slope_x, slope_y = z10 - z00, z01 - z00
    twist = z11 - z10 - z01 + z00
    ground_mid = z00 + slope_x * fx + slope_y * fy + twist * fx * fy
    ground_linear = slope_x * dfx + slope_y * dfy + twist * (fx * dfy + fy * dfx)
    quadratic = -twist * dfx * dfy
    linear = delta[:, 2] - ground_linear
    value_mid = a[:, 2] + t_mid * delta[:, 2] - ground_mid
    return quadratic, linear, value_mid


def _first_where(
    mask: NDArray[np.bool_], seg: IntArray, values: FloatArray, n_segments: int
) -> FloatArray:
    """Per segment, `values` at the first piece where `mask` holds (one always does)."""
    hits = np.flatnonzero(mask)
    _, first_hit = np.unique(seg[hits], return_index=True)
    result = np.zeros(n_segments)
    result[seg[hits[first_hit]]] = values[hits[first_hit]]
    return result
