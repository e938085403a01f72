"""A coarse lattice over the DEM for the terrain-aware search, with per-edge terrain figures.

Lattice nodes are grid cell centres every `stride` cells in both directions (plus the last row and
column, so the lattice spans the whole map); edges join each node to its 16-neighbourhood (steps
(1, 0), (1, 1) and the knight's (1, 2) in every direction). For every edge the *chord* is the
straight line joining the ground at its two ends; `chord_min_m` / `chord_max_m` are the lowest
and highest height of that chord above the bilinear ground along the edge (0 at the ends, so
min <= 0 <= max). A leg flown at h_a AGL at one end and h_b at the other keeps its AGL between
min(h_a, h_b) + chord_min and max(h_a, h_b) + chord_max: that is what the search needs to know
about the terrain under an edge, independent of the AGL band (which only shifts the window).

The figures are sampled (about two samples per cell crossed, fewer on very large lattices), not
exact; the search keeps a margin and every leg of a route it returns is checked exactly
(`exact.agl_extremes`). A lattice depends only on the terrain and the stride, so it is kept
with the terrain (`Terrain.derived`): repeated plans on one terrain build it once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.terrain import Terrain

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

# undirected 16-neighbourhood: (d_col, d_row) in lattice steps
NEIGHBOUR_STEPS = ((1, 0), (0, 1), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1))
_SAMPLES_PER_CELL = 2.0
_MAX_SAMPLES = 1_200_000  # all edges together: a 4 M-cell DEM's lattice in about 0.15 s


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class Lattice:
    """Nodes (N,) and undirected edges (E,) of the search lattice.

    `col_index` / `row_index` are the grid column and row-from-the-south of the lattice
    columns / rows; node n is lattice row n // n_cols, column n % n_cols."""

    stride: int
    col_index: IntArray  # (n_cols,)
    row_index: IntArray  # (n_rows,)
    xy_m: FloatArray  # (N, 2)
    ground_m: FloatArray  # (N,)
    edge_a: IntArray  # (E,)
    edge_b: IntArray  # (E,)
    length_m: FloatArray  # (E,) horizontal
    chord_min_m: FloatArray  # (E,) <= 0
    chord_max_m: FloatArray  # (E,) >= 0

    @property
    def n_nodes(self) -> int:
        return int(self.ground_m.size)

    @property
    def spacing_m(self) -> float:
        """The largest distance between neighbouring lattice rows or columns."""
        xs, ys = self.xy_m[: self.col_index.size, 0], self.xy_m[:: self.col_index.size, 1]
        return float(max(np.diff(xs).max(initial=0.0), np.diff(ys).max(initial=0.0)))


def lattice_stride(terrain: Terrain, max_nodes: int) -> int:
    """The smallest stride (cells) whose lattice has at most `max_nodes` nodes."""
    cells = terrain.rows * terrain.cols
    stride = max(1, math.ceil(math.sqrt(cells / max(max_nodes, 4))))
    while _axis(terrain.cols, stride).size * _axis(terrain.rows, stride).size > max_nodes:
        stride += 1
    return stride


def terrain_lattice(terrain: Terrain, stride: int) -> Lattice:
    """The lattice of `stride` over `terrain`, built once per terrain and stride."""
    return terrain.derived(("terrain-lattice", stride), lambda: _build(terrain, stride))


def _axis(size: int, stride: int) -> IntArray:
    """Grid indices 0, stride, 2 stride, ... and the last index."""
    index = np.arange(0, size, stride)
    if index[-1] != size - 1:
        index = np.append(index, size - 1)
    return index.astype(np.intp)


def _build(terrain: Terrain, stride: int) -> Lattice:
    cols, rows = _axis(terrain.cols, stride), _axis(terrain.rows, stride)
    n_cols, n_rows = cols.size, rows.size
    grid_s = terrain.elevation_m[::-1]  # row 0 south
    ground = grid_s[np.ix_(rows, cols)].reshape(-1)
    x = np.tile(cols * terrain.cell_x_m, n_rows)
    y = np.repeat(rows * terrain.cell_y_m, n_cols)
    lattice_col = np.tile(np.arange(n_cols), n_rows)
    lattice_row = np.repeat(np.arange(n_rows), n_cols)
    edge_a: list[IntArray] = []
    edge_b: list[IntArray] = []
    for d_col, d_row in NEIGHBOUR_STEPS:
        c, r = lattice_col + d_col, lattice_row + d_row
        ok = (c >= 0) & (c < n_cols) & (r >= 0) & (r < n_rows)
        start = np.flatnonzero(ok)
        edge_a.append(start)
        edge_b.append(r[ok] * n_cols + c[ok])
    a, b = np.concatenate(edge_a).astype(np.intp), np.concatenate(edge_b).astype(np.intp)
    xy = np.column_stack([x, y]).astype(np.float64)
    delta = xy[b] - xy[a]
    length = np.hypot(delta[:, 0], delta[:, 1])
    chord_min, chord_max = _chord_extremes(terrain, xy, ground, a, b)
    return Lattice(stride, cols, rows, xy, ground, a, b, length, chord_min, chord_max)


def _chord_extremes(
    terrain: Terrain, xy: FloatArray, ground: FloatArray, a: IntArray, b: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Sampled (min, max) height of each edge's ground chord above the ground, (E,) each.

    Edges of one length get the same number of samples, so each length class is one
    vectorised block; about `_SAMPLES_PER_CELL` per cell crossed, fewer when the whole
    lattice would exceed `_MAX_SAMPLES`."""
    delta = xy[b] - xy[a]
    cells = np.maximum(
        np.abs(delta[:, 0]) / terrain.cell_x_m, np.abs(delta[:, 1]) / terrain.cell_y_m
    )
    density = min(_SAMPLES_PER_CELL, _MAX_SAMPLES / max(float(cells.sum()), 1.0))
    counts = np.maximum(np.ceil(cells * density).astype(np.intp), 1) + 1  # samples incl. ends
    low = np.zeros(a.size)
    high = np.zeros(a.size)
    for count in np.unique(counts):
        pick = np.flatnonzero(counts == count)
        t = np.linspace(0.0, 1.0, int(count) + 1)[1:-1]  # interior samples
        if t.size == 0:
            continue
        px = xy[a[pick], 0][:, None] + delta[pick, 0][:, None] * t
        py = xy[a[pick], 1][:, None] + delta[pick, 1][:, None] * t
        chord = ground[a[pick]][:, None] + (ground[b[pick]] - ground[a[pick]])[:, None] * t
        above = chord - terrain.height_at(px, py)
        low[pick] = np.minimum(above.min(axis=1), 0.0)
        high[pick] = np.maximum(above.max(axis=1), 0.0)
    return low, high
