"""The fence a plan implies, and the exact path-in-fence check."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs_planner.planning.fence import (
    Fence,
    FenceCircle,
    check_path_in_fence,
    fence_for_path,
    points_in_polygon,
)
from gcs_planner.planning.geometry import densify, point_segment_distance
from gcs_planner.planning.polygon import polyline_outside_polygon
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import Scenario


def _problem(threats: list[dict[str, float | None]]) -> PlanningProblem:
    from gcs_planner.planning.terrain import Terrain

    scenario = Scenario.model_validate(
        {
            "version": 1,
            "name": "fence",
            "origin": {"lat_deg": 0.0, "lon_deg": 0.0},
            "terrain": {"grid_m": [[0.0] * 11] * 11, "cell_size_m": 100.0},
            "start": {"x_m": 50.0, "y_m": 500.0, "agl_m": 100.0},
            "goal": {"x_m": 950.0, "y_m": 500.0, "agl_m": 100.0},
            "threats": threats,
            "uav": {"diameter_m": 2.0, "danger_margin_m": 10.0, "min_agl_m": 50, "max_agl_m": 300},
        }
    )
    terrain = Terrain(np.zeros((11, 11)), 100.0, 100.0)
    return PlanningProblem.from_scenario(scenario, terrain)


def test_threats_flown_over_are_left_out_with_the_reason() -> None:
    problem = _problem(
        [
            {"x_m": 500.0, "y_m": 800.0, "radius_m": 100.0, "top_m": None},
            {"x_m": 500.0, "y_m": 500.0, "radius_m": 100.0, "top_m": 40.0},
            {"x_m": 500.0, "y_m": 150.0, "radius_m": 100.0, "top_m": 40.0},
        ]
    )
    path = np.array([[50.0, 500.0, 100.0], [950.0, 500.0, 100.0]])
    fence = fence_for_path(problem, path)
    assert [c.threat for c in fence.circles] == [0, 2]
    assert [o.threat for o in fence.left_out] == [1]
    assert "flies over" in fence.left_out[0].reason
    assert fence.polygon_m.tolist() == [[0, 0], [1000, 0], [1000, 1000], [0, 1000]]
    assert check_path_in_fence(path, fence).inside


def test_a_leg_cutting_a_circle_between_its_ends_is_caught() -> None:
    fence = Fence(
        polygon_m=np.array([[0.0, 0.0], [1000, 0], [1000, 1000], [0, 1000]]),
        circles=[FenceCircle(0, 500.0, 520.0, 30.0)],
    )
    check = check_path_in_fence(np.array([[0.0, 500.0], [1000.0, 500.0]]), fence)
    assert not check.inside
    assert "threats[0] by 10.0 m" in check.reasons[0]


def test_a_leg_leaving_a_concave_polygon_between_inside_vertices_is_caught() -> None:
    # A U shape: both ends inside the arms, the straight leg crosses the notch.
    u_shape = np.array([[0, 0], [300, 0], [300, 300], [200, 300], [200, 100], [100, 100],
                        [100, 300], [0, 300]], dtype=float)  # fmt: skip
    fence = Fence(polygon_m=u_shape)
    path = np.array([[50.0, 250.0], [250.0, 250.0]])
    assert points_in_polygon(path, u_shape).all()
    check = check_path_in_fence(path, fence)
    assert not check.inside and "crosses an edge" in check.reasons[0]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-50, 1050), st.floats(-50, 1050)), min_size=2, max_size=6),
    st.floats(200, 800),
    st.floats(200, 800),
    st.floats(5, 300),
)
def test_exact_check_never_passes_what_a_dense_check_fails(
    points: list[tuple[float, float]], cx: float, cy: float, radius: float
) -> None:
    square = np.array([[0.0, 0.0], [1000, 0], [1000, 1000], [0, 1000]])
    fence = Fence(polygon_m=square, circles=[FenceCircle(0, cx, cy, radius)])
    path = np.array(points, dtype=float)
    dense = densify(path, 0.01)
    inside = points_in_polygon(dense, square).all()
    outside_circle = (np.hypot(dense[:, 0] - cx, dense[:, 1] - cy) >= radius - 1e-6).all()
    if not (inside and outside_circle):
        assert not check_path_in_fence(path, fence).inside


# --- the fence of real plans, and the scenario's boundary ------------------------------------

SMALL_PLAN = {"particles": 40, "iterations": 25, "nodes": 4}
LOW_THREAT = {"x_m": 1000.0, "y_m": 1000.0, "radius_m": 150.0, "top_m": 110.0}  # ground 100 m
CORRIDOR = [[0.0, 700.0], [2000.0, 700.0], [2000.0, 1300.0], [0.0, 1300.0]]


def _planner_scenarios() -> list[tuple[str, PlanningProblem]]:
    from .scenarios import blocked_problem, problem_from, scenario_data

    wall = {"x_m": 1000.0, "y_m": 1000.0, "radius_m": 200.0, "top_m": None}
    return [
        ("blocked", blocked_problem()),
        ("flat", problem_from(scenario_data())),
        ("overflown", problem_from(scenario_data(threats=[LOW_THREAT]))),
        ("loiter", problem_from(scenario_data(goal=scenario_data()["start"], loiter=True))),
        ("corridor", problem_from(scenario_data(threats=[wall], boundary=CORRIDOR))),
    ]


@pytest.mark.parametrize("seed", [1, 2])
def test_every_feasible_plan_of_the_planner_scenarios_is_inside_its_fence(seed: int) -> None:
    from gcs_planner.planning.planner import PlanOptions, plan

    feasible = 0
    for name, problem in _planner_scenarios():
        result = plan(problem, PlanOptions(seed=seed, **SMALL_PLAN))  # type: ignore[arg-type]
        if not result.feasible:
            continue
        feasible += 1
        fence = fence_for_path(problem, result.path_local)
        check = check_path_in_fence(result.path_local, fence)
        assert check.inside, (name, check.reasons)
        assert len(fence.circles) + len(fence.left_out) == problem.n_threats
        for circle in fence.circles:  # no circle under the flown path
            d = point_segment_distance(
                result.path_local[:-1, 0], result.path_local[:-1, 1],
                result.path_local[1:, 0], result.path_local[1:, 1],
                np.array(circle.x_m), np.array(circle.y_m),
            )  # fmt: skip
            assert float(d.min()) >= circle.radius_m - 1e-6, name
    assert feasible >= 4


def test_a_threat_the_plan_flies_over_is_left_out_with_the_reason() -> None:
    from gcs_planner.planning.planner import PlanOptions, plan

    from .scenarios import problem_from, scenario_data

    problem = problem_from(scenario_data(threats=[LOW_THREAT]))
    result = plan(problem, PlanOptions(**SMALL_PLAN))  # type: ignore[arg-type]
    assert result.feasible
    fence = fence_for_path(problem, result.path_local)
    assert fence.circles == [] and [out.threat for out in fence.left_out] == [0]
    assert "flies over" in fence.left_out[0].reason and "110 m AMSL" in fence.left_out[0].reason


def test_boundary_is_the_fence_polygon_and_the_checker_keeps_the_path_in_it() -> None:
    from gcs_planner.planning.feasibility import PathChecker

    from .scenarios import problem_from, scenario_data

    problem = problem_from(scenario_data(boundary=CORRIDOR))
    assert problem.boundary_m is not None and problem.boundary_m.shape == (4, 2)
    inside = np.array([[100.0, 1000.0, 150.0], [1900.0, 1000.0, 150.0]])
    fence = fence_for_path(problem, inside)
    assert fence.polygon_source == "boundary" and fence.polygon_m.tolist() == CORRIDOR
    checker = PathChecker(problem)
    assert checker.check(inside).feasible
    detour = np.array([[100.0, 1000.0, 150.0], [1000.0, 1500.0, 150.0], [1900.0, 1000.0, 150.0]])
    check = checker.check(detour)
    assert not check.feasible and check.violation_m > 0
    assert any("leaves the boundary" in reason for reason in check.reasons)
    assert not check_path_in_fence(detour, fence_for_path(problem, detour)).inside
    # The same detour without a boundary is fine: the terrain's extent is the fence.
    assert PathChecker(problem_from(scenario_data())).check(detour).feasible


def test_a_plan_that_must_leave_its_boundary_is_infeasible_with_the_reason() -> None:
    from gcs_planner.planning.planner import PlanOptions, plan

    from .scenarios import problem_from, scenario_data

    # An unbounded threat fills the corridor: every way round leaves the boundary.
    wall = {"x_m": 1000.0, "y_m": 1000.0, "radius_m": 320.0, "top_m": None}
    problem = problem_from(scenario_data(threats=[wall], boundary=CORRIDOR))
    result = plan(problem, PlanOptions(**SMALL_PLAN))  # type: ignore[arg-type]
    assert not result.feasible
    assert any("boundary" in reason for reason in result.reasons), result.reasons


@pytest.mark.parametrize(
    ("boundary", "field", "reason"),
    [
        ([[0.0, 0.0], [2000.0, 0.0]], "boundary", "at least 3"),
        ([[0.0, 0.0], [1000.0, 0.0], [2000.0, 0.0]], "boundary", "no area"),
        ([[0.0, 0.0], [1000.0, 0.0], [1000.0, 2000.0], [0.0, 2000.0]], "boundary", "goal"),
        ([[500.0, 0.0], [2000.0, 0.0], [2000.0, 2000.0], [500.0, 2000.0]], "boundary", "start"),
        ([[0.0, 0.0], [2000.0, 0.0], [2000.0, 1e9]], "boundary[2][1]", "less than or equal"),
        ([[0.0, 0.0], [2000.0, 0.0], [2000.0, "x"]], "boundary[2][1]", "number"),
    ],
)
def test_a_bad_boundary_is_refused_naming_it(
    boundary: list[list[object]], field: str, reason: str
) -> None:
    from gcs_planner.planning.errors import ScenarioError

    from .scenarios import problem_from, scenario_data

    with pytest.raises(ScenarioError) as caught:
        problem_from(scenario_data(boundary=boundary))
    assert caught.value.field == field and reason in caught.value.reason


def test_a_non_finite_boundary_vertex_is_refused() -> None:
    import json

    from gcs_planner.planning.errors import ScenarioError
    from gcs_planner.planning.scenario import parse_scenario

    from .scenarios import scenario_data

    text = json.dumps(scenario_data(boundary=[[0, 0], [2000, 0], [2000, 2000]]))
    data = json.loads(text.replace("[2000, 2000]", "[NaN, 2000]"))
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    assert caught.value.field == "boundary[2][0]"


@pytest.mark.parametrize(
    ("rally", "field"),
    [
        ({"x_m": 5000.0, "y_m": 100.0, "agl_m": 50.0}, "rally[0].x_m"),
        ({"x_m": 100.0, "y_m": -1.0, "agl_m": 50.0}, "rally[0].y_m"),
        ({"x_m": 100.0, "y_m": 100.0, "agl_m": 40000.0}, "rally[0].agl_m"),
        ({"x_m": 100.0, "y_m": 100.0}, "rally[0].agl_m"),
    ],
)
def test_bad_rally_points_are_refused_naming_the_field(rally: dict[str, float], field: str) -> None:
    from gcs_planner.planning.errors import ScenarioError

    from .scenarios import problem_from, scenario_data

    with pytest.raises(ScenarioError) as caught:
        problem_from(scenario_data(rally=[rally]))
    assert caught.value.field == field


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.2, 1.0), min_size=3, max_size=8),
    st.lists(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)), min_size=2, max_size=5),
)
def test_polygon_check_never_passes_what_dense_sampling_fails(
    radii: list[float], points: list[tuple[float, float]]
) -> None:
    """A star-shaped (often concave) polygon around the origin against random polylines."""
    angles = np.linspace(0.0, 2 * np.pi, len(radii), endpoint=False)
    polygon = np.column_stack([np.cos(angles), np.sin(angles)]) * np.array(radii)[:, None]
    path = np.array(points, dtype=float)
    dense = densify(path, 0.002)
    if not points_in_polygon(dense, polygon).all():
        assert polyline_outside_polygon(path, polygon) is not None
