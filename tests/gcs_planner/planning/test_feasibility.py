"""Dense verification: a ridge between nodes, threats, the AGL band, the grid."""

from __future__ import annotations

import numpy as np
import pytest

from gcs_planner.planning.cost import PathCost
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.smoothing import smooth_path

from .scenarios import problem_from, scenario_data


def _ridge_grid() -> list[list[float]]:
    """Flat at 100 m with a one-cell ridge of 200 m along x = 1000 m (column 20)."""
    grid = np.full((41, 41), 100.0)
    grid[:, 20] = 200.0
    return grid.tolist()


def test_a_ridge_between_nodes_is_caught() -> None:
    problem = problem_from(scenario_data(terrain={"grid_m": _ridge_grid(), "cell_size_m": 50.0}))
    # Nodes at 600 m and 1400 m, both 50 m AGL: only the segment between them crosses the ridge.
    path = np.array(
        [problem.start_m, [600.0, 1000.0, 150.0], [1400.0, 1000.0, 150.0], problem.goal_m]
    )
    check = PathChecker(problem).check(path)
    assert not check.feasible
    assert check.min_agl_m == pytest.approx(-50.0)
    assert any("below min_agl_m" in reason for reason in check.reasons)
    # A node-only check (the SPSO reference's) would pass: every vertex is 50 m AGL.
    vertex_agl = path[:, 2] - problem.terrain.height_at(path[:, 0], path[:, 1])
    assert (vertex_agl >= problem.min_agl_m).all()
    # The optimiser's sparse samples see the ridge too, through the conservative envelope.
    cost = PathCost(problem, 2)
    assert cost.path_breakdown(path[None]).violation[0] > 0


def test_a_clear_path_passes_with_its_figures() -> None:
    problem = problem_from(
        scenario_data(threats=[{"x_m": 1000.0, "y_m": 1300.0, "radius_m": 100.0}])
    )
    path = np.array([problem.start_m, problem.goal_m])
    check = PathChecker(problem).check(path)
    assert check.feasible and check.reasons == []
    assert check.min_agl_m == pytest.approx(50.0) and check.max_agl_m == pytest.approx(50.0)
    assert check.min_threat_clearance_m == pytest.approx(300.0 - 102.0)


def test_entering_a_collision_zone_is_caught() -> None:
    problem = problem_from(
        scenario_data(threats=[{"x_m": 1000.0, "y_m": 1050.0, "radius_m": 100.0}])
    )
    check = PathChecker(problem).check(np.array([problem.start_m, problem.goal_m]))
    assert not check.feasible
    assert check.min_threat_clearance_m == pytest.approx(-52.0)
    assert "threats[0]" in check.reasons[0]


def test_overflying_a_threat_with_a_top() -> None:
    threat = {"x_m": 1000.0, "y_m": 1000.0, "radius_m": 100.0, "top_m": 140.0}
    problem = problem_from(scenario_data(threats=[threat]))
    check = PathChecker(problem).check(np.array([problem.start_m, problem.goal_m]))  # 150 m AMSL
    assert check.feasible
    assert check.min_threat_clearance_m == float("inf")


def test_too_high_and_outside_the_grid() -> None:
    problem = problem_from(scenario_data())
    high = PathChecker(problem).check(np.array([[100.0, 1000.0, 150.0], [500.0, 1000.0, 300.0]]))
    assert not high.feasible and "above max_agl_m" in high.reasons[0]
    outside = PathChecker(problem).check(np.array([[100.0, 1000.0, 150.0], [-50.0, 1000.0, 150.0]]))
    assert not outside.feasible and "leaves the terrain grid" in outside.reasons[0]


def test_malformed_paths_are_infeasible_not_errors() -> None:
    checker = PathChecker(problem_from(scenario_data()))
    assert not checker.check(np.zeros((1, 3))).feasible
    assert not checker.check(np.array([[0.0, 0.0, np.nan], [1.0, 1.0, 1.0]])).feasible


@pytest.mark.parametrize("kind", ["cubic", "pchip", "none"])
def test_smoothing_passes_through_the_points_densely(kind: str) -> None:
    points = np.array(
        [[0.0, 0.0, 10.0], [100.0, 50.0, 20.0], [200.0, 0.0, 10.0], [300.0, 80.0, 0.0]]
    )
    dense = smooth_path(points, 2.5, kind)  # type: ignore[arg-type]
    assert np.linalg.norm(np.diff(dense, axis=0), axis=1).max() <= 2.5 + 1e-9
    for point in points:
        assert np.linalg.norm(dense - point, axis=1).min() < 1e-6
    np.testing.assert_array_equal(dense[0], points[0])
    np.testing.assert_array_equal(dense[-1], points[-1])


def test_smoothing_handles_repeated_points() -> None:
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [20.0, 5.0, 0.0]])
    dense = smooth_path(points, 1.0)
    assert np.isfinite(dense).all()
