"""Point-segment distance, densification and points at a distance along a polyline."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs_planner.planning.geometry import (
    cumulative_arc_length,
    densify,
    point_segment_distance,
    points_at_arc_length,
)

coord = st.floats(-1e4, 1e4, allow_nan=False)
metres = st.floats(-1e4, 1e4).map(lambda value: round(value, 3))  # mm, no subnormals


def _d(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    args = [np.array(v) for v in (ax, ay, bx, by, px, py)]
    return float(point_segment_distance(*args))


def test_hand_cases() -> None:
    assert _d(0, 0, 10, 0, 5, 3) == 3.0  # beside the middle
    assert _d(0, 0, 10, 0, -3, 4) == 5.0  # beyond the start: distance to the end point
    assert _d(0, 0, 10, 0, 13, -4) == 5.0  # beyond the end
    assert _d(2, 2, 2, 2, 5, 6) == 5.0  # zero-length segment


@settings(max_examples=80, deadline=None)
@given(ax=coord, ay=coord, bx=coord, by=coord, px=coord, py=coord)
def test_distance_properties(
    ax: float, ay: float, bx: float, by: float, px: float, py: float
) -> None:
    d = _d(ax, ay, bx, by, px, py)
    assert d >= 0.0
    to_ends = min(math.hypot(px - ax, py - ay), math.hypot(px - bx, py - by))
    assert d <= to_ends + 1e-6
    assert abs(d - _d(bx, by, ax, ay, px, py)) < 1e-6  # symmetric in the end points
    # The line's perpendicular distance is a lower bound.
    length = math.hypot(bx - ax, by - ay)
    if length > 1e-3:
        perpendicular = abs((bx - ax) * (ay - py) - (ax - px) * (by - ay)) / length
        assert d >= perpendicular - 1e-6 * max(1.0, perpendicular)


@settings(max_examples=50, deadline=None)
@given(t=st.floats(0.0, 1.0), ax=coord, ay=coord, bx=coord, by=coord)
def test_points_on_the_segment_are_at_distance_zero(
    t: float, ax: float, ay: float, bx: float, by: float
) -> None:
    px, py = ax + t * (bx - ax), ay + t * (by - ay)
    assert _d(ax, ay, bx, by, px, py) < 1e-6 * max(1.0, abs(ax) + abs(bx) + abs(ay) + abs(by))


def test_densify_bounds_the_step_and_keeps_the_points() -> None:
    points = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 7.0, 3.0]])
    dense = densify(points, 2.5)
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    assert steps.max() <= 2.5 + 1e-12
    for point in points:
        assert np.isclose(dense, point).all(axis=1).any()
    np.testing.assert_array_equal(dense[0], points[0])
    np.testing.assert_array_equal(dense[-1], points[-1])


@settings(max_examples=60, deadline=None)
@given(
    points=st.lists(st.tuples(metres, metres), min_size=2, max_size=6),
    fractions=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8),
)
def test_points_at_arc_length_lie_on_the_polyline_at_that_distance(
    points: list[tuple[float, float]], fractions: list[float]
) -> None:
    polyline = np.array(points)
    arc = cumulative_arc_length(polyline)
    assert arc[0] == 0.0 and (np.diff(arc) >= 0).all()
    at = arc[-1] * np.array(fractions)
    found = points_at_arc_length(polyline, arc, at)
    scale = 1e-6 * max(1.0, float(arc[-1]))
    for point, distance in zip(found, at, strict=True):
        # On some segment of the polyline ...
        gaps = [_d(*polyline[i], *polyline[i + 1], *point) for i in range(len(polyline) - 1)]
        assert min(gaps) <= scale
        # ... and the length of the polyline up to it is the distance asked for.
        segment = int(np.clip(np.searchsorted(arc, distance, side="right") - 1, 0, len(arc) - 2))
        along = arc[segment] + float(np.hypot(*(point - polyline[segment])))
        assert abs(along - distance) <= scale
    ends = points_at_arc_length(polyline, arc, np.array([-1.0, 0.0, arc[-1], arc[-1] + 1.0]))
    np.testing.assert_allclose(ends, polyline[[0, 0, -1, -1]], atol=scale)
