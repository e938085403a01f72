"""Terrain grid: local frame and bilinear interpolation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.terrain import Terrain

finite = st.floats(-1000.0, 1000.0, allow_nan=False)


def test_cell_centres_follow_the_local_frame() -> None:
    grid = np.arange(12, dtype=float).reshape(3, 4)  # row 0 north
    terrain = Terrain(grid, 10.0, 20.0)
    assert (terrain.rows, terrain.cols) == (3, 4)
    assert terrain.width_m == 30.0 and terrain.height_m == 40.0
    for r in range(3):
        for c in range(4):
            x, y = np.array([c * 10.0]), np.array([(2 - r) * 20.0])
            assert terrain.height_at(x, y)[0] == pytest.approx(grid[r, c])
    assert terrain.min_m == 0.0 and terrain.max_m == 11.0


def test_outside_points_take_the_nearest_edge() -> None:
    terrain = Terrain(np.array([[1.0, 2.0], [3.0, 4.0]]), 1.0, 1.0)
    heights = terrain.height_at(np.array([-5.0, 9.0, 0.5]), np.array([-5.0, 9.0, 0.5]))
    np.testing.assert_allclose(heights, [3.0, 2.0, 2.5])


def test_shapes_are_preserved() -> None:
    terrain = Terrain(np.zeros((5, 5)), 1.0, 1.0)
    assert terrain.height_at(np.zeros((2, 3, 4)), np.zeros((2, 3, 4))).shape == (2, 3, 4)


@settings(max_examples=60, deadline=None)
@given(
    a=finite,
    b=finite,
    c=finite,
    fx=st.floats(0.0, 1.0),
    fy=st.floats(0.0, 1.0),
    dx=st.floats(0.5, 100.0),
    dy=st.floats(0.5, 100.0),
)
def test_bilinear_is_exact_on_planes(
    a: float, b: float, c: float, fx: float, fy: float, dx: float, dy: float
) -> None:
    rows, cols = 6, 7
    xs = np.arange(cols) * dx
    ys = (rows - 1 - np.arange(rows)) * dy
    grid = a + b * xs[None, :] / 100.0 + c * ys[:, None] / 100.0
    terrain = Terrain(grid, dx, dy)
    x, y = np.array([fx * terrain.width_m]), np.array([fy * terrain.height_m])
    expected = a + b * x / 100.0 + c * y / 100.0
    np.testing.assert_allclose(terrain.height_at(x, y), expected, rtol=1e-9, atol=1e-7)


def test_bad_grids_are_refused() -> None:
    with pytest.raises(ScenarioError, match="terrain"):
        Terrain(np.zeros(5), 1.0, 1.0)
    with pytest.raises(ScenarioError, match="cell_y_m"):
        Terrain(np.zeros((3, 3)), 1.0, -2.0)


def test_grid_is_read_only() -> None:
    terrain = Terrain(np.zeros((3, 3)), 1.0, 1.0)
    with pytest.raises(ValueError, match="read-only"):
        terrain.elevation_m[0, 0] = 5.0
