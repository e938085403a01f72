"""The web map's base layer: a terrain as a hillshade PNG with contour lines, and its geometry.

Pure rendering (numpy and matplotlib's Agg canvas, no pyplot, no I/O) plus two picklable entry
points for the service's isolated helper (`stored_hillshade_png`, `stored_terrain_meta`), which
read a stored terrain from the database the way the plan checker does.

The image covers the cells' outer edges: x from -cell_x_m / 2 to (cols - 1/2) * cell_x_m, y the
same with rows (the south-west cell centre is (0, 0)); `terrain_meta` gives those bounds and a
coarse copy of the heights (rows north to south) for the page's altitude profile.
"""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LightSource
from matplotlib.figure import Figure
from numpy.typing import NDArray

from gcs_planner.planning.terrain import Terrain
from gcs_planner.storage.db import Database
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.terrain_io import read_terrain_bytes

MAX_IMAGE_PX = 1024  # the longer side of the PNG
MAX_SHADED_CELLS_PER_SIDE = 1024  # larger grids are strided before shading
MAX_PROFILE_CELLS_PER_SIDE = 128
CONTOUR_LEVELS = 12
PNG_COMPRESS_LEVEL = 3
NICE_STEPS_M = (1, 2, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000, 5000)


def _stride(rows: int, cols: int, max_side: int) -> int:
    return max(1, math.ceil(max(rows, cols) / max_side))


def contour_step_m(min_m: float, max_m: float, levels: int = CONTOUR_LEVELS) -> float:
    """The smallest "nice" contour interval that draws at most `levels` lines over the range."""
    span = max(max_m - min_m, 0.0)
    for step in NICE_STEPS_M:
        if span / step <= levels:
            return float(step)
    return float(NICE_STEPS_M[-1] * math.ceil(span / (levels * NICE_STEPS_M[-1])))


def hillshade_png(terrain: Terrain) -> bytes:
    """The terrain shaded from the north-west, coloured by height, with labelled contours."""
    stride = _stride(terrain.rows, terrain.cols, MAX_SHADED_CELLS_PER_SIDE)
    grid: NDArray[np.float64] = terrain.elevation_m[::stride, ::stride]
    dx_m, dy_m = terrain.cell_x_m * stride, terrain.cell_y_m * stride
    width_m = terrain.cols * terrain.cell_x_m
    height_m = terrain.rows * terrain.cell_y_m
    scale = MAX_IMAGE_PX / max(width_m, height_m)
    width_px, height_px = max(1, round(width_m * scale)), max(1, round(height_m * scale))
    dpi = 100.0
    figure = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    axes = figure.add_axes((0.0, 0.0, 1.0, 1.0))
    axes.set_axis_off()
    extent = (-terrain.cell_x_m / 2, width_m - terrain.cell_x_m / 2)
    extent_y = (-terrain.cell_y_m / 2, height_m - terrain.cell_y_m / 2)
    low, high = float(np.min(grid)), float(np.max(grid))
    shaded: Any
    if high > low:
        light = LightSource(azdeg=315, altdeg=45)
        colours = _colormap()
        shaded = light.shade(grid, cmap=colours, blend_mode="soft", vert_exag=1.0, dx=dx_m, dy=dy_m)
    else:
        shaded = np.full((*grid.shape, 3), 0.75)
    axes.imshow(shaded, extent=(*extent, *extent_y), origin="upper", interpolation="bilinear")
    axes.set_xlim(*extent)
    axes.set_ylim(*extent_y)
    if high > low:
        step = contour_step_m(low, high)
        levels = np.arange(math.ceil(low / step) * step, high + step / 2, step)
        xs = np.arange(grid.shape[1]) * dx_m
        ys = (terrain.rows - 1) * terrain.cell_y_m - np.arange(grid.shape[0]) * dy_m
        lines = axes.contour(xs, ys, grid, levels=levels, colors="#3b2f1e", linewidths=0.6)
        axes.clabel(lines, fontsize=7, fmt="%.0f m", inline=True)
    buffer = io.BytesIO()
    # zlib level 3: a quarter of the default level's encoding time for a 6 % larger file
    figure.savefig(buffer, format="png", dpi=dpi, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return buffer.getvalue()


def _colormap() -> Any:
    from matplotlib import colormaps

    return colormaps["gist_earth"]


def terrain_meta(terrain: Terrain) -> dict[str, Any]:
    """Size, bounds of the image in local metres, height range, contour step, coarse heights."""
    stride = _stride(terrain.rows, terrain.cols, MAX_PROFILE_CELLS_PER_SIDE)
    coarse = terrain.elevation_m[::stride, ::stride]
    return {
        "rows": terrain.rows,
        "cols": terrain.cols,
        "cell_x_m": terrain.cell_x_m,
        "cell_y_m": terrain.cell_y_m,
        "min_m": terrain.min_m,
        "max_m": terrain.max_m,
        "contour_step_m": contour_step_m(terrain.min_m, terrain.max_m),
        "bounds_m": {
            "x_min": -terrain.cell_x_m / 2,
            "y_min": -terrain.cell_y_m / 2,
            "x_max": (terrain.cols - 0.5) * terrain.cell_x_m,
            "y_max": (terrain.rows - 0.5) * terrain.cell_y_m,
        },
        "heights": {
            "top_y_m": (terrain.rows - 1) * terrain.cell_y_m,
            "dx_m": terrain.cell_x_m * stride,
            "dy_m": terrain.cell_y_m * stride,
            "rows_north_to_south": [[round(float(v), 1) for v in row] for row in coarse],
        },
    }


def _stored(db_path: str, terrain_id: str, max_cells: int) -> Terrain | None:
    stored = TerrainRepository(Database(db_path)).file(terrain_id)
    if stored is None:
        return None
    return read_terrain_bytes(stored.data, stored.filename, stored.cell_size_m, max_cells)


def stored_hillshade_png(db_path: str, terrain_id: str, max_cells: int) -> bytes | None:
    """For the isolated helper: the stored terrain's PNG, None when there is no such terrain."""
    terrain = _stored(db_path, terrain_id, max_cells)
    return hillshade_png(terrain) if terrain is not None else None


def stored_terrain_meta(db_path: str, terrain_id: str, max_cells: int) -> dict[str, Any] | None:
    """For the isolated helper: the stored terrain's `terrain_meta`, None when there is none."""
    terrain = _stored(db_path, terrain_id, max_cells)
    return terrain_meta(terrain) if terrain is not None else None
