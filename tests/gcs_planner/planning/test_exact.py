"""Exact segment extremes: AGL over bilinear terrain and clearance from capped cylinders."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs_planner.planning.exact import (
    agl_extremes,
    segment_agl_extremes,
    segment_threat_clearance,
)
from gcs_planner.planning.terrain import Terrain

FloatArray = np.ndarray
_DENSE_STEP_M = 0.01
_FLOAT_SLACK_M = 1e-6


def _dense_t(a: FloatArray, b: FloatArray) -> FloatArray:
    """Parameters 1 cm apart (3-D) along the longest of the segments."""
    longest = float(np.linalg.norm(b - a, axis=1).max())
    return np.linspace(0.0, 1.0, max(2, math.ceil(longest / _DENSE_STEP_M) + 1))


def _dense_agl(terrain: Terrain, a: FloatArray, b: FloatArray) -> FloatArray:
    t = _dense_t(a, b)
    points = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
    result: FloatArray = points[..., 2] - terrain.height_at(points[..., 0], points[..., 1])
    return result


@st.composite
def terrains(draw: st.DrawFn) -> Terrain:
    rows = draw(st.integers(2, 6))
    cols = draw(st.integers(2, 6))
    heights = draw(arrays(np.float64, (rows, cols), elements=st.floats(-50.0, 50.0)))
    cell_x = draw(st.floats(1.0, 15.0))
    cell_y = draw(st.floats(1.0, 15.0))
    return Terrain(heights, cell_x, cell_y)


@st.composite
def segments(draw: st.DrawFn, terrain: Terrain) -> tuple[FloatArray, FloatArray]:
    """1-3 segments, some reaching up to 20 % beyond the grid (clamped heights), some
    vertical or horizontal."""
    count = draw(st.integers(1, 3))
    x = st.floats(-0.2 * terrain.width_m, 1.2 * terrain.width_m)
    y = st.floats(-0.2 * terrain.height_m, 1.2 * terrain.height_m)
    z = st.floats(-60.0, 60.0)
    ends = [[draw(x), draw(y), draw(z)] for _ in range(2 * count)]
    a, b = np.array(ends[:count]), np.array(ends[count:])
    kind = draw(st.sampled_from(["free", "vertical", "level", "axis"]))
    if kind == "vertical":
        b[:, :2] = a[:, :2]
    elif kind == "level":
        b[:, 2] = a[:, 2]
    elif kind == "axis":
        b[:, 1] = a[:, 1]
    return a, b


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_exact_agl_never_passes_what_a_1cm_dense_check_fails(data: st.DataObject) -> None:
    terrain = data.draw(terrains())
    a, b = data.draw(segments(terrain))
    extremes = agl_extremes(terrain, a, b)
    dense = _dense_agl(terrain, a, b)
    assert (extremes.min_agl_m <= dense.min(axis=1) + _FLOAT_SLACK_M).all()
    assert (extremes.max_agl_m >= dense.max(axis=1) - _FLOAT_SLACK_M).all()
    # ... and is attained: the reported point really has that AGL (not merely a lower bound).
    for t, value in ((extremes.t_min, extremes.min_agl_m), (extremes.t_max, extremes.max_agl_m)):
        assert ((t >= 0.0) & (t <= 1.0)).all()
        point = a + t[:, None] * (b - a)
        at_point = point[:, 2] - terrain.height_at(point[:, 0], point[:, 1])
        np.testing.assert_allclose(at_point, value, atol=1e-7)


def test_knife_ridge_between_samples() -> None:
    """A one-cell 30 m knife ridge crossed obliquely: the minimum sits on the ridge line,
    which a sampled check at half a cell steps over."""
    grid = np.zeros((3, 3))
    grid[:, 1] = 100.0  # the middle column, x = 30 m, is the ridge
    terrain = Terrain(grid, 30.0, 30.0)
    a = np.array([[7.0, 0.0, 140.0]])
    b = np.array([[52.0, 60.0, 140.0]])
    low, high = segment_agl_extremes(terrain, a, b)
    assert low[0] == 40.0  # 140 m flown over the 100 m ridge top
    ends = _agl_at(terrain, a[0], b[0], np.array([0.0, 1.0]))
    assert math.isclose(high[0], ends.max())  # the ground falls away from the crest both ways
    sampled = _agl_at(terrain, a[0], b[0], np.linspace(0.0, 1.0, 4))  # 25 m steps: no crest
    assert sampled.min() > 60.0


def test_saddle_vertex_inside_a_cell() -> None:
    """A diagonal across a saddle cell: the AGL is a quadratic with its extreme mid-cell."""
    terrain = Terrain(np.array([[0.0, 10.0], [10.0, 0.0]]), 10.0, 10.0)  # rows north to south
    # The north-west and south-east corners are 0, the others 10: along the diagonal from the
    # north-west to the south-east corner the ground is h(t) = 20 t (1 - t), 5 m at the middle.
    extremes = agl_extremes(terrain, np.array([[0.0, 10.0, 20.0]]), np.array([[10.0, 0.0, 20.0]]))
    assert math.isclose(extremes.min_agl_m[0], 15.0)
    assert math.isclose(extremes.t_min[0], 0.5)
    assert math.isclose(extremes.max_agl_m[0], 20.0)


def test_outside_the_grid_heights_are_clamped() -> None:
    terrain = Terrain(np.array([[0.0, 0.0], [0.0, 50.0]]), 10.0, 10.0)  # south-east corner 50
    low, high = segment_agl_extremes(
        terrain, np.array([[10.0, -20.0, 100.0]]), np.array([[30.0, -20.0, 100.0]])
    )
    assert low[0] == 50.0 and high[0] == 50.0  # beyond the corner: the corner's height


def _agl_at(terrain: Terrain, a: FloatArray, b: FloatArray, t: FloatArray) -> FloatArray:
    points = a[None, :] + t[:, None] * (b - a)[None, :]
    result: FloatArray = points[:, 2] - terrain.height_at(points[:, 0], points[:, 1])
    return result


coordinate = st.floats(-100.0, 100.0)


@settings(max_examples=150, deadline=None)
@given(
    a=arrays(np.float64, (2, 3), elements=coordinate),
    b=arrays(np.float64, (2, 3), elements=coordinate),
    threat_x=arrays(np.float64, 3, elements=coordinate),
    threat_y=arrays(np.float64, 3, elements=coordinate),
    radius=arrays(np.float64, 3, elements=st.floats(1.0, 60.0)),
    top=arrays(np.float64, 3, elements=st.one_of(st.just(math.inf), coordinate)),
)
def test_exact_clearance_never_passes_what_a_1cm_dense_check_fails(
    a: FloatArray,
    b: FloatArray,
    threat_x: FloatArray,
    threat_y: FloatArray,
    radius: FloatArray,
    top: FloatArray,
) -> None:
    clearance = segment_threat_clearance(a, b, threat_x, threat_y, radius, top)
    assert clearance.shape == (2, 3)
    t = _dense_t(a, b)
    points = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]  # (S, N, 3)
    distance = np.hypot(
        points[..., 0, None] - threat_x, points[..., 1, None] - threat_y
    )  # (S, N, K)
    below = points[..., 2, None] < top
    dense = np.where(below, distance - radius, np.inf).min(axis=1)  # (S, K)
    assert (clearance <= dense + _FLOAT_SLACK_M).all()
    # Where the dense check sees the segment below the top, the exact figure is within a
    # sample step of it (it is the infimum, not a loose bound).
    seen = np.isfinite(dense)
    assert (clearance[seen] >= dense[seen] - 2 * _DENSE_STEP_M - _FLOAT_SLACK_M).all()


def test_clearance_hand_cases() -> None:
    threat = (np.array([50.0]), np.array([0.0]), np.array([10.0]))
    level = segment_threat_clearance(
        np.array([[0.0, 20.0, 5.0]]), np.array([[100.0, 20.0, 5.0]]), *threat, np.array([math.inf])
    )
    assert level[0, 0] == 10.0  # passes 20 m from the axis of a 10 m cylinder
    above = segment_threat_clearance(
        np.array([[0.0, 0.0, 30.0]]), np.array([[100.0, 0.0, 40.0]]), *threat, np.array([30.0])
    )
    assert above[0, 0] == math.inf  # at or above the top all the way
    # Climbing from 0 m to 100 m along the axis's line, top 25 m: only x < 25 m is below it,
    # and the closest point of that part to the axis at x = 50 m is x = 25 m.
    crossing = segment_threat_clearance(
        np.array([[0.0, 0.0, 0.0]]), np.array([[100.0, 0.0, 100.0]]), *threat, np.array([25.0])
    )
    assert math.isclose(crossing[0, 0], 25.0 - 10.0)  # below 25 m only up to x = 25 m
