"""The threat term: the culled evaluation equals the dense one."""

from __future__ import annotations

import numpy as np
import pytest

from gcs_planner.planning.threat_cost import Segments, ThreatArrays, culled, dense, threat_terms


def _case(seed: int, threats: int, tops: bool) -> tuple[ThreatArrays, Segments]:
    rng = np.random.default_rng(seed)
    paths = rng.uniform(0.0, 1000.0, (40, 7, 3))
    paths[:5, :, :2] = paths[:5, :1, :2] + rng.normal(0.0, 20.0, (5, 7, 2))  # a few tight paths
    paths[6, 3] = paths[6, 2]  # a zero-length segment
    top = rng.uniform(0.0, 1000.0, threats) if tops else None
    arrays = ThreatArrays(
        x_m=rng.uniform(0.0, 1000.0, threats),
        y_m=rng.uniform(0.0, 1000.0, threats),
        danger_radius_m=rng.uniform(20.0, 150.0, threats),
        clear_above_m=top,
        margin_m=25.0,
    )
    return arrays, Segments.of(paths[..., 0], paths[..., 1], paths[..., 2], tops)


@pytest.mark.parametrize(
    ("seed", "threats", "tops"), [(0, 3, False), (1, 30, True), (2, 60, False)]
)
def test_culled_equals_dense(seed: int, threats: int, tops: bool) -> None:
    arrays, segments = _case(seed, threats, tops)
    expected = dense(arrays, segments)
    for danger, want in zip(culled(arrays, segments), expected, strict=True):
        np.testing.assert_allclose(danger, want, rtol=1e-10, atol=1e-9)
    for chosen, want in zip(threat_terms(arrays, segments), expected, strict=True):
        np.testing.assert_allclose(chosen, want, rtol=1e-10, atol=1e-9)
    assert expected[0].shape == (40,) and (expected[0] >= 0).all() and (expected[1] >= 0).all()
    assert expected[0].max() > 0  # the random case does come near some threats


def test_far_threats_cost_nothing_either_way() -> None:
    arrays = ThreatArrays(np.array([5000.0]), np.array([5000.0]), np.array([10.0]), None, 5.0)
    x = np.array([[0.0, 100.0, 200.0]])
    segments = Segments.of(x, x, x, False)
    for terms in (dense(arrays, segments), culled(arrays, segments)):
        assert terms[0][0] == 0.0 and terms[1][0] == 0.0
