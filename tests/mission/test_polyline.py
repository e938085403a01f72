"""Point-to-polyline distances against brute-force sampling."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mission.polyline import path_length_m, point_segment_distance, points_to_polyline_distance

coords = st.floats(-1000.0, 1000.0)


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, (5, 3), elements=coords), arrays(np.float64, (4, 3), elements=coords))
def test_polyline_distance_matches_dense_sampling(points: np.ndarray, line: np.ndarray) -> None:
    exact = points_to_polyline_distance(points, line)
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    dense = np.concatenate([a + t * (b - a) for a, b in itertools.pairwise(line)])
    brute = np.linalg.norm(points[:, None, :] - dense[None, :, :], axis=2).min(axis=1)
    step = max(float(np.linalg.norm(np.diff(line, axis=0), axis=1).max()) / 2000.0, 0.0)
    assert np.all(exact <= brute + 1e-9)
    assert np.all(brute <= exact + step + 1e-9)
    for index, point in enumerate(points):
        single = point_segment_distance(point[None, :], line[0], line[1])[0]
        assert exact[index] <= single + 1e-9


def test_degenerate_segments_and_lengths() -> None:
    point = np.array([[3.0, 4.0, 0.0]])
    same = np.zeros(3)
    assert point_segment_distance(point, same, same)[0] == 5.0
    assert points_to_polyline_distance(point, np.zeros((1, 3)))[0] == 5.0
    assert points_to_polyline_distance(point, np.zeros((3, 3)))[0] == 5.0
    assert path_length_m(np.array([[0.0, 0, 0], [3, 4, 0], [3, 4, 12]])) == 17.0
