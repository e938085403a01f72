"""Coarse terrain envelopes for the optimiser's sparse clearance samples.

The grid is cut into blocks of `block` x `block` cells; each block keeps the highest and the
lowest elevation in and around it (widened by one cell, since a bilinear sample near a block's
edge also depends on the neighbouring cells). A sample is checked against its block's highest
ground for the lower AGL bound and its lowest ground for the upper bound: conservative for the
whole block, at the cost of one nearest-block lookup per sample.

Blocks come in levels: level l has blocks of `block * 2**l` cells, up to one block for the
whole grid. A segment is looked up at the finest level whose blocks are at least as long as
the gap between its samples, so a long segment is still covered end to end (more
conservatively) instead of being sampled at a few points. The final verification stays exact.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.terrain import Terrain

FloatArray = NDArray[Any]  # float32 or float64
IntArray = NDArray[np.intp]


def _pool(grid: NDArray[np.float64], block: int, reduce: str) -> NDArray[np.float64]:
    """Per-block max or min of `grid` (edges padded by repetition)."""
    return _shaped(grid, block).__getattribute__(reduce)(axis=(1, 3))  # type: ignore[no-any-return]


def _shaped(grid: NDArray[np.float64], block: int) -> NDArray[np.float64]:
    """(rows/b, b, cols/b, b) view of `grid` padded by repetition to multiples of b."""
    rows, cols = grid.shape
    padded = np.pad(grid, ((0, (-rows) % block), (0, (-cols) % block)), mode="edge")
    return padded.reshape(padded.shape[0] // block, block, padded.shape[1] // block, block)


def _widened_blocks(grid: NDArray[np.float64], block: int, reduce: str) -> NDArray[np.float64]:
    """Per-block max (or min) over each block and the ring of cells around it.

    One pass over the grid for the blocks, then only the blocks' edge rows, columns and
    corners (O(cells / block)) for the ring."""
    pick = np.maximum if reduce == "max" else np.minimum
    shaped = _shaped(grid, block)
    result: NDArray[np.float64] = getattr(shaped, reduce)(axis=(1, 3))
    edges = {
        "first_row": getattr(shaped[:, 0, :, :], reduce)(axis=-1),
        "last_row": getattr(shaped[:, -1, :, :], reduce)(axis=-1),
        "first_col": getattr(shaped[:, :, :, 0], reduce)(axis=1),
        "last_col": getattr(shaped[:, :, :, -1], reduce)(axis=1),
    }
    # Neighbours along rows (block row i - 1 ends next to row i's start) and columns.
    pick(result[1:], edges["last_row"][:-1], out=result[1:])
    pick(result[:-1], edges["first_row"][1:], out=result[:-1])
    pick(result[:, 1:], edges["last_col"][:, :-1], out=result[:, 1:])
    pick(result[:, :-1], edges["first_col"][:, 1:], out=result[:, :-1])
    # Diagonal neighbours contribute one corner cell each.
    pick(result[1:, 1:], shaped[:-1, -1, :-1, -1], out=result[1:, 1:])
    pick(result[1:, :-1], shaped[:-1, -1, 1:, 0], out=result[1:, :-1])
    pick(result[:-1, 1:], shaped[1:, 0, :-1, -1], out=result[:-1, 1:])
    pick(result[:-1, :-1], shaped[1:, 0, 1:, 0], out=result[:-1, :-1])
    return result


def _levels(grid: NDArray[np.float64], block: int, reduce: str) -> list[NDArray[np.float64]]:
    levels = [_widened_blocks(grid, block, reduce)]
    while levels[-1].shape != (1, 1):
        levels.append(_pool(levels[-1], 2, reduce))
    return levels


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class TerrainEnvelope:
    """Per-block highest and lowest ground of every level, flattened and concatenated, in the
    working dtype. Block (i, j) of a level counts from the south-west: i along y, j along x."""

    high: FloatArray  # highest ground per block, all levels
    low: FloatArray  # lowest ground per block, all levels
    offsets: IntArray  # (levels,) where each level starts in high/low
    block_rows: IntArray  # (levels,)
    block_cols: IntArray  # (levels,)
    inv_block_x: float  # 1 / block width of level 0 (m)
    inv_block_y: float
    half_cell_x: float
    half_cell_y: float
    width_m: float
    height_m: float

    @property
    def block_cols32(self) -> NDArray[np.int32]:
        return self.block_cols.astype(np.int32)

    @property
    def offsets32(self) -> NDArray[np.int32]:
        return self.offsets.astype(np.int32)

    @property
    def levels(self) -> int:
        return int(self.offsets.size)

    @classmethod
    def build(
        cls, terrain: Terrain, block: int, dtype: type[np.floating] = np.float32
    ) -> TerrainEnvelope:
        # Blocks wider than the grid's short side would only pad it (to block x block cells);
        # a segment that needs longer blocks is looked up at a coarser level anyway.
        block = max(min(int(block), terrain.rows, terrain.cols), 1)
        grid = terrain.elevation_m[::-1]  # block row 0 is the southern edge (y = 0)
        highs, lows = _levels(grid, block, "max"), _levels(grid, block, "min")
        sizes = [level.size for level in highs]
        # Cell centres sit at c * dx, so block j covers x in [(j*b - 0.5) dx, ((j+1)*b - 0.5) dx).
        return cls(
            high=np.concatenate([level.ravel() for level in highs]).astype(dtype),
            low=np.concatenate([level.ravel() for level in lows]).astype(dtype),
            offsets=np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp),
            block_rows=np.array([level.shape[0] for level in highs], dtype=np.intp),
            block_cols=np.array([level.shape[1] for level in highs], dtype=np.intp),
            inv_block_x=1.0 / (block * terrain.cell_x_m),
            inv_block_y=1.0 / (block * terrain.cell_y_m),
            half_cell_x=0.5 * terrain.cell_x_m,
            half_cell_y=0.5 * terrain.cell_y_m,
            width_m=terrain.width_m,
            height_m=terrain.height_m,
        )

    def shifted(self, floor_m: float, ceiling_m: float) -> TerrainEnvelope:
        """The same blocks with `high + floor_m` and `low + ceiling_m`: the lowest and highest
        allowed altitude per block for an AGL band [floor_m, ceiling_m]."""
        return replace(
            self,
            high=self.high + self.high.dtype.type(floor_m),
            low=self.low + self.low.dtype.type(ceiling_m),
        )

    def lookup(self, x_m: FloatArray, y_m: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(high, low) of the level-0 blocks holding the points (clamped to the grid)."""
        j = ((x_m + self.half_cell_x) * self.inv_block_x).astype(np.intp)
        i = ((y_m + self.half_cell_y) * self.inv_block_y).astype(np.intp)
        np.clip(j, 0, self.block_cols[0] - 1, out=j)
        np.clip(i, 0, self.block_rows[0] - 1, out=i)
        index = i * self.block_cols[0] + j
        return self.high.take(index), self.low.take(index)

    def lookup_segments(
        self,
        x0_m: FloatArray,
        y0_m: FloatArray,
        dx_m: FloatArray,
        dy_m: FloatArray,
        t: FloatArray,
        gaps: int | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """(high, low), each (s, P * S), at fractions t ((s, 1), increasing in [0, 1]) along the
        (P, S) segments that start at (x0, y0) and run (dx, dy), each at the level whose blocks
        span the gap between consecutive samples (1 / `gaps` of the segment; default: t is
        interior, s + 1 gaps); points beyond the grid's edges are clamped."""
        # Clamp both ends into the grid, so every sample lies inside it (segments are convex).
        x0 = np.clip(x0_m.reshape(-1), 0.0, self.width_m)
        y0 = np.clip(y0_m.reshape(-1), 0.0, self.height_m)
        dx = np.clip(x0_m.reshape(-1) + dx_m.reshape(-1), 0.0, self.width_m) - x0
        dy = np.clip(y0_m.reshape(-1) + dy_m.reshape(-1), 0.0, self.height_m) - y0
        if gaps is None:
            gaps = t.size + 1  # t holds interior samples only: the ends make s + 1 gaps
        spans = np.maximum(np.abs(dx) * self.inv_block_x, np.abs(dy) * self.inv_block_y)
        spans *= 1.0 / gaps
        level = np.ceil(np.log2(np.maximum(spans, 1.0))).astype(np.intp)
        np.minimum(level, self.levels - 1, out=level)
        scale = np.ldexp(1.0, -level).astype(x0.dtype)  # block size of each segment's level
        inv_x = scale * x0.dtype.type(self.inv_block_x)
        inv_y = scale * x0.dtype.type(self.inv_block_y)
        j = t * (dx * inv_x)
        j += (x0 + self.half_cell_x) * inv_x
        i = t * (dy * inv_y)
        i += (y0 + self.half_cell_y) * inv_y
        index = i.astype(np.int32)
        index *= self.block_cols32[level]
        index += j.astype(np.int32)
        index += self.offsets32[level]
        return self.high.take(index, mode="clip"), self.low.take(index, mode="clip")
