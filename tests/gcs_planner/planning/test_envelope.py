"""The optimiser's terrain envelope: conservative at every sample, at every segment length."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs_planner.planning.cost import PathCost
from gcs_planner.planning.envelope import TerrainEnvelope
from gcs_planner.planning.terrain import Terrain

from .scenarios import problem_from, scenario_data

RNG = np.random.default_rng(11)
TERRAIN = Terrain(RNG.normal(100.0, 30.0, (37, 53)), 7.0, 9.0)
ENVELOPE = TerrainEnvelope.build(TERRAIN, 3, np.float64)
unit = st.floats(0.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(ax=unit, ay=unit, bx=unit, by=unit)
def test_every_sample_is_bounded_by_its_block(ax: float, ay: float, bx: float, by: float) -> None:
    w, h = TERRAIN.width_m, TERRAIN.height_m
    x0, y0 = np.array([[ax * w]]), np.array([[ay * h]])
    dx, dy = np.array([[(bx - ax) * w]]), np.array([[(by - ay) * h]])
    t = (np.arange(1, 6) / 6.0)[:, None]
    high, low = ENVELOPE.lookup_segments(x0, y0, dx, dy, t)
    ground = TERRAIN.height_at(x0.ravel() + t * dx.ravel(), y0.ravel() + t * dy.ravel())
    assert (high >= ground - 1e-9).all()
    assert (low <= ground + 1e-9).all()


@settings(max_examples=40, deadline=None)
@given(fx=unit, fy=unit)
def test_level_zero_points_are_bounded(fx: float, fy: float) -> None:
    x, y = np.array([fx * TERRAIN.width_m]), np.array([fy * TERRAIN.height_m])
    high, low = ENVELOPE.lookup(x, y)
    ground = TERRAIN.height_at(x, y)
    assert high[0] >= ground[0] - 1e-9 and low[0] <= ground[0] + 1e-9


def test_levels_reach_a_single_block() -> None:
    assert ENVELOPE.block_rows[-1] == 1 and ENVELOPE.block_cols[-1] == 1
    assert ENVELOPE.high[-1] == TERRAIN.max_m and ENVELOPE.low[-1] == TERRAIN.min_m


def test_a_long_segment_over_a_narrow_ridge_is_seen() -> None:
    grid = np.full((41, 41), 100.0)
    grid[:, 23] = 300.0  # a one-cell ridge that few samples would straddle
    problem = problem_from(scenario_data(terrain={"grid_m": grid.tolist(), "cell_size_m": 50.0}))
    cost = PathCost(problem, 1, samples_per_segment=3, precision="float64")
    path = np.array([[[100.0, 1000.0, 150.0], [1000.0, 1000.0, 150.0], [1900.0, 1000.0, 150.0]]])
    assert cost.path_breakdown(path).violation[0] > 0
    exact = PathCost(problem, 1, samples_per_segment=3, precision="float64", clearance="exact")
    assert exact.path_breakdown(path).violation[0] == 0  # the exact samples step over it


def test_blocks_match_a_widened_reference() -> None:
    from scipy.ndimage import maximum_filter, minimum_filter

    grid = np.random.default_rng(3).normal(0.0, 50.0, (23, 31))
    terrain = Terrain(grid, 1.0, 1.0)
    for block in (1, 2, 4, 5):
        envelope = TerrainEnvelope.build(terrain, block, np.float64)
        south_up = grid[::-1]
        for reduce, widen, values in (
            ("max", maximum_filter, envelope.high),
            ("min", minimum_filter, envelope.low),
        ):
            wide = widen(south_up, size=3, mode="nearest")
            rows, cols = wide.shape
            padded = np.pad(wide, ((0, (-rows) % block), (0, (-cols) % block)), mode="edge")
            shaped = padded.reshape(padded.shape[0] // block, block, -1, block)
            expected = getattr(shaped, reduce)(axis=(1, 3)).ravel()
            np.testing.assert_array_equal(values[: expected.size], expected)
