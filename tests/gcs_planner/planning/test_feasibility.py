"""Exact verification: a ridge between nodes, knife ridges between samples, threats, the AGL
band, the grid, climb limits, and the exact check against a 1 cm dense one."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs_planner.planning.cost import PathCost
from gcs_planner.planning.feasibility import TOLERANCE_M, PathChecker
from gcs_planner.planning.geometry import densify
from gcs_planner.planning.problem import PlanningProblem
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


def _knife_problem() -> PlanningProblem:
    """30 m cells, flat at 0 m with a one-cell knife ridge of 100 m along x = 60 m."""
    grid = np.zeros((5, 5))
    grid[:, 2] = 100.0
    uav = {"diameter_m": 2.0, "danger_margin_m": 10.0, "min_agl_m": 30.0, "max_agl_m": 200.0}
    return problem_from(
        scenario_data(
            terrain={"grid_m": grid.tolist(), "cell_size_m": 30.0},
            start={"x_m": 0.0, "y_m": 10.0, "agl_m": 140.0},
            goal={"x_m": 110.0, "y_m": 100.0, "agl_m": 140.0},
            uav=uav,
        )
    )


def test_the_knife_ridge_minimum_is_the_true_one() -> None:
    """Samples half a cell apart along the leg straddle the crest; the exact check finds it."""
    problem = _knife_problem()
    path = np.array([problem.start_m, problem.goal_m])  # 140 m AMSL, crosses the crest
    check = PathChecker(problem).check(path)
    assert check.min_agl_m == pytest.approx(40.0)  # 140 m over the 100 m crest
    assert check.feasible and check.violation_m == 0.0
    low = path.copy()
    low[:, 2] = 125.0  # 25 m over the crest, 125 m over the plains on either side
    failing = PathChecker(problem).check(low)
    assert not failing.feasible and failing.min_agl_m == pytest.approx(25.0)
    assert failing.violation_m == pytest.approx(5.0)
    assert "at (60.0, 59.1) m" in failing.reasons[0]  # where the leg crosses the crest
    dense = densify(low, PathChecker(problem).max_step_m)
    sampled = dense[:, 2] - problem.terrain.height_at(dense[:, 0], dense[:, 1])
    assert sampled.min() > 30.0  # what the old half-cell sampling reported: a pass


def test_violation_is_zero_exactly_when_feasible() -> None:
    problem = problem_from(
        scenario_data(threats=[{"x_m": 1000.0, "y_m": 1050.0, "radius_m": 100.0}])
    )
    into_threat = PathChecker(problem).check(np.array([problem.start_m, problem.goal_m]))
    assert not into_threat.feasible and into_threat.violation_m == pytest.approx(52.0)
    too_high = PathChecker(problem).check(
        np.array([[100.0, 500.0, 150.0], [500.0, 500.0, 300.0]])
    )  # ends 200 m AGL, 80 m over the ceiling
    assert not too_high.feasible and too_high.violation_m == pytest.approx(80.0)
    fine = PathChecker(problem).check(np.array([[100.0, 500.0, 150.0], [500.0, 500.0, 200.0]]))
    assert fine.feasible and fine.violation_m == 0.0
    malformed = PathChecker(problem).check(np.zeros((1, 3)))
    assert not malformed.feasible and malformed.violation_m == float("inf")


def test_climb_and_descent_limits() -> None:
    uav = {
        "diameter_m": 2.0,
        "danger_margin_m": 20.0,
        "min_agl_m": 30.0,
        "max_agl_m": 120.0,
        "max_climb_deg": 10.0,
        "max_descent_deg": 5.0,
    }
    problem = problem_from(scenario_data(uav=uav))
    checker = PathChecker(problem)
    rise_m = 100.0 * math.tan(math.radians(10.0))
    at_limit = np.array([[100.0, 500.0, 150.0], [200.0, 500.0, 150.0 + rise_m]])
    assert checker.check(at_limit).feasible
    steeper = at_limit.copy()
    steeper[1, 2] += 0.5
    check = checker.check(steeper)
    assert not check.feasible and "steeper than max_climb_deg 10" in check.reasons[0]
    assert check.violation_m == pytest.approx(0.5)
    descending = at_limit[::-1].copy()  # the same leg flown down: 10 deg > 5 deg
    assert "max_descent_deg 5" in checker.check(descending).reasons[0]
    unlimited = PathChecker(problem_from(scenario_data()))
    assert unlimited.check(steeper).feasible


finite = st.floats(-40.0, 40.0)


@st.composite
def checked_problems(draw: st.DrawFn) -> tuple[PlanningProblem, np.ndarray]:
    """A small random grid, a band, up to two threats (some with tops) and a random
    polyline over the grid."""
    rows, cols = draw(st.integers(2, 5)), draw(st.integers(2, 5))
    cell_m = draw(st.floats(2.0, 12.0))
    grid = np.array([[draw(finite) for _ in range(cols)] for _ in range(rows)])
    width_m, height_m = (cols - 1) * cell_m, (rows - 1) * cell_m
    threats = [
        {
            "x_m": draw(st.floats(0.0, width_m)),
            "y_m": draw(st.floats(0.0, height_m)),
            "radius_m": draw(st.floats(0.5, 6.0)),
            "top_m": draw(st.one_of(st.none(), st.floats(-20.0, 60.0))),
        }
        for _ in range(draw(st.integers(0, 2)))
    ]
    uav = {"diameter_m": 0.5, "danger_margin_m": 1.0, "min_agl_m": 10.0, "max_agl_m": 60.0}
    data = scenario_data(
        terrain={"grid_m": grid[::-1].tolist(), "cell_size_m": cell_m},
        start={"x_m": 0.0, "y_m": 0.0, "agl_m": 10.0},
        goal={"x_m": width_m, "y_m": height_m, "agl_m": 10.0},
        threats=[],
        uav=uav,
    )
    problem = problem_from(data)
    problem = dataclasses.replace(
        problem,
        threat_x_m=np.array([t["x_m"] for t in threats], dtype=np.float64),
        threat_y_m=np.array([t["y_m"] for t in threats], dtype=np.float64),
        threat_radius_m=np.array([t["radius_m"] for t in threats], dtype=np.float64),
        threat_top_m=np.array(
            [np.inf if t["top_m"] is None else t["top_m"] for t in threats], dtype=np.float64
        ),
    )
    count = draw(st.integers(2, 4))
    points = np.array(
        [
            [draw(st.floats(0.0, width_m)), draw(st.floats(0.0, height_m)), draw(finite) + 40.0]
            for _ in range(count)
        ]
    )
    return problem, points


@settings(max_examples=120, deadline=None)
@given(case=checked_problems())
def test_the_exact_check_never_passes_what_a_1cm_dense_check_fails(
    case: tuple[PlanningProblem, np.ndarray],
) -> None:
    problem, points = case
    check = PathChecker(problem).check(points)
    dense = densify(points, 0.01)
    agl = dense[:, 2] - problem.terrain.height_at(dense[:, 0], dense[:, 1])
    slack = TOLERANCE_M - 1e-6  # the exact check's own rounding tolerance, just inside it
    dense_fails = bool(agl.min() < problem.min_agl_m - slack)
    dense_fails |= bool(agl.max() > problem.max_agl_m + slack)
    if problem.n_threats:
        distance = np.hypot(
            dense[:, 0, None] - problem.threat_x_m, dense[:, 1, None] - problem.threat_y_m
        )
        below = dense[:, 2, None] < problem.clear_above_m - slack
        inside = below & (distance < problem.collision_radius_m - slack)
        dense_fails |= bool(inside.any())
    if dense_fails:
        assert not check.feasible
    assert check.min_agl_m <= agl.min() + 1e-9 and check.max_agl_m >= agl.max() - 1e-9
    assert (check.violation_m == 0.0) is check.feasible
