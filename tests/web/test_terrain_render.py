"""The hillshade renderer: contour steps, the image's bounds in local metres, the coarse heights
the page's profile reads, and a PNG of the terrain's aspect for any grid."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from gcs_planner.planning.terrain import Terrain
from gcs_planner.terrain_render import (
    CONTOUR_LEVELS,
    MAX_IMAGE_PX,
    MAX_PROFILE_CELLS_PER_SIDE,
    NICE_STEPS_M,
    contour_step_m,
    hillshade_png,
    terrain_meta,
)

heights = st.floats(-500, 9000, allow_nan=False)


@given(heights, st.floats(0, 20000, allow_nan=False))
def test_contour_step_is_nice_and_draws_at_most_the_levels(low: float, span: float) -> None:
    step = contour_step_m(low, low + span)
    assert span / step <= CONTOUR_LEVELS + 1e-9
    smaller = [s for s in NICE_STEPS_M if s < step]
    if step in NICE_STEPS_M and smaller:  # the next nicer step would draw too many lines
        assert span / smaller[-1] > CONTOUR_LEVELS


@settings(max_examples=40, deadline=None)
@given(
    st.integers(2, 400),
    st.integers(2, 400),
    st.floats(0.5, 200, allow_nan=False),
    st.floats(0.5, 200, allow_nan=False),
    st.integers(0, 2**32 - 1),
)
def test_meta_bounds_cover_the_cells_and_heights_are_the_grids(
    rows: int, cols: int, cell_x_m: float, cell_y_m: float, seed: int
) -> None:
    grid = np.random.default_rng(seed).uniform(0, 1000, (rows, cols))
    meta = terrain_meta(Terrain(grid, cell_x_m, cell_y_m))
    bounds = meta["bounds_m"]
    assert np.isclose(bounds["x_max"] - bounds["x_min"], cols * cell_x_m)
    assert np.isclose(bounds["y_max"] - bounds["y_min"], rows * cell_y_m)
    assert np.isclose(bounds["x_min"], -cell_x_m / 2) and np.isclose(bounds["y_min"], -cell_y_m / 2)
    coarse = np.array(meta["heights"]["rows_north_to_south"])
    assert max(coarse.shape) <= MAX_PROFILE_CELLS_PER_SIDE
    stride = round(meta["heights"]["dx_m"] / cell_x_m)
    assert np.allclose(coarse, grid[::stride, ::stride], atol=0.05)
    assert np.isclose(meta["heights"]["top_y_m"], (rows - 1) * cell_y_m)


@settings(max_examples=6, deadline=None)
@given(st.integers(3, 60), st.integers(3, 60), st.booleans())
def test_the_png_has_the_terrains_aspect(rows: int, cols: int, flat: bool) -> None:
    grid = np.zeros((rows, cols)) if flat else np.add.outer(np.arange(rows), np.arange(cols))
    png = hillshade_png(Terrain(grid.astype(np.float64), 30.0, 20.0))
    width, height = Image.open(io.BytesIO(png)).size
    assert max(width, height) <= MAX_IMAGE_PX + 1
    assert abs(width / height - (cols * 30.0) / (rows * 20.0)) < 0.05 * width / height + 2 / height
