"""The terrain grid in the local frame, with vectorised bilinear height lookup.

Local frame: x east, y north, metres. Row 0 of `elevation_m` is north; the south-west cell
centre is (0, 0) and cell (r, c) is at x = c * cell_x_m, y = (rows - 1 - r) * cell_y_m.
Points outside the grid take the height of the nearest edge (clamped).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.errors import ScenarioError

FloatArray = NDArray[np.float64]
T = TypeVar("T")
ArrayT = TypeVar("ArrayT", NDArray[np.float32], NDArray[np.float64])


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class Terrain:
    """A (rows, cols) float64 elevation grid, metres AMSL, row 0 north."""

    elevation_m: FloatArray
    cell_x_m: float
    cell_y_m: float
    _flat: FloatArray = field(init=False, repr=False, compare=False)
    _derived: dict[Hashable, Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        grid = np.ascontiguousarray(self.elevation_m, dtype=np.float64)
        if grid.ndim != 2 or grid.shape[0] < 2 or grid.shape[1] < 2:
            raise ScenarioError("terrain", f"needs a 2-D grid of at least 2 x 2, got {grid.shape}")
        for name, size in (("cell_x_m", self.cell_x_m), ("cell_y_m", self.cell_y_m)):
            if not (np.isfinite(size) and size > 0):
                raise ScenarioError(f"terrain.{name}", f"must be a positive cell size, got {size}")
        grid.setflags(write=False)
        object.__setattr__(self, "elevation_m", grid)
        object.__setattr__(self, "cell_x_m", float(self.cell_x_m))
        object.__setattr__(self, "cell_y_m", float(self.cell_y_m))
        object.__setattr__(self, "_flat", grid.reshape(-1))
        object.__setattr__(self, "_derived", {})

    def derived(self, key: Hashable, build: Callable[[], T]) -> T:
        """A value computed from this (immutable) grid once and kept with it, e.g. the
        optimiser's envelopes: repeated plans on one terrain do not pay for them again."""
        if key not in self._derived:
            self._derived[key] = build()
        value: T = self._derived[key]
        return value

    @property
    def rows(self) -> int:
        return int(self.elevation_m.shape[0])

    @property
    def cols(self) -> int:
        return int(self.elevation_m.shape[1])

    @property
    def width_m(self) -> float:
        """East-west extent between the outer cell centres."""
        return (self.cols - 1) * self.cell_x_m

    @property
    def height_m(self) -> float:
        """North-south extent between the outer cell centres."""
        return (self.rows - 1) * self.cell_y_m

    @property
    def min_m(self) -> float:
        return float(np.nanmin(self.elevation_m))

    @property
    def max_m(self) -> float:
        return float(np.nanmax(self.elevation_m))

    def contains(self, x_m: float, y_m: float) -> bool:
        return 0.0 <= x_m <= self.width_m and 0.0 <= y_m <= self.height_m

    def height_at(self, x_m: FloatArray, y_m: FloatArray) -> FloatArray:
        """Bilinear elevation (m AMSL) at local points; x_m and y_m of any matching shape."""
        return bilinear(
            self._flat,
            self.rows,
            self.cols,
            np.asarray(x_m, dtype=np.float64) * (1.0 / self.cell_x_m),
            np.asarray(y_m, dtype=np.float64) * (1.0 / self.cell_y_m),
        )


def bilinear(flat: ArrayT, rows: int, cols: int, col: ArrayT, row_s: ArrayT) -> ArrayT:
    """Bilinear lookup in a row-major (rows, cols) grid flattened to `flat`, row 0 north.

    `col` and `row_s` are fractional column and row-from-the-south indices (any matching
    shapes, clamped to the grid); the result has their shape and `flat`'s dtype."""
    col = np.clip(col, 0.0, cols - 1.0)
    row_s = np.clip(row_s, 0.0, rows - 1.0)
    c0 = np.minimum(col.astype(np.intp), cols - 2)
    s0 = np.minimum(row_s.astype(np.intp), rows - 2)
    fx = col - c0.astype(col.dtype)
    fy = row_s - s0.astype(row_s.dtype)
    south = (rows - 1 - s0) * cols + c0  # the southern row of the cell pair
    north = south - cols
    z_s = flat.take(south)
    z_s += (flat.take(south + 1) - z_s) * fx
    z_n = flat.take(north)
    z_n += (flat.take(north + 1) - z_n) * fx
    z_n -= z_s
    z_n *= fy
    z_s += z_n
    result: ArrayT = z_s
    return result
