"""Altitude repair of small AGL misses, and the planner's use of it."""

from __future__ import annotations

import numpy as np
import pytest

from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.geometry import densify
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.repair import repair_altitude

from .scenarios import problem_from, scenario_data


@pytest.fixture(scope="module")
def flat() -> PlanningProblem:
    return problem_from(scenario_data())  # ground 100 m, band [30, 120] m AGL


def _line(z_m: float) -> np.ndarray:
    return densify(
        np.array([[100.0, 1000.0, 150.0], [1000.0, 1000.0, z_m], [1900.0, 1000.0, 150.0]]), 25.0
    )


def test_small_misses_are_moved_just_inside_the_band(flat: PlanningProblem) -> None:
    path = _line(125.0)  # dips to 25 m AGL, 5 m under the band
    assert not PathChecker(flat).check(path).feasible
    repaired = repair_altitude(flat, path, max_change_m=9.0)
    assert repaired is not None
    fixed, change_m = repaired
    assert change_m == pytest.approx(5.5)  # to 0.5 m inside the band
    np.testing.assert_array_equal(fixed[:, :2], path[:, :2])  # the track is unchanged
    assert PathChecker(flat).check(fixed).feasible
    inside = (path[:, 2] - 100.0) >= 30.0
    np.testing.assert_array_equal(fixed[inside], path[inside])  # only the misses move


def test_large_misses_are_not_repaired(flat: PlanningProblem) -> None:
    assert repair_altitude(flat, _line(110.0), max_change_m=9.0) is None  # 20 m under


def test_a_path_inside_the_band_is_returned_as_is(flat: PlanningProblem) -> None:
    path = _line(160.0)
    repaired = repair_altitude(flat, path, max_change_m=9.0)
    assert repaired is not None and repaired[1] == 0.0 and repaired[0] is path


def test_the_planner_repairs_unless_paper_faithful(
    flat: PlanningProblem, monkeypatch: pytest.MonkeyPatch
) -> None:
    import gcs_planner.planning.planner as planner_module

    def dipping(points: np.ndarray, step_m: float, kind: str = "cubic") -> np.ndarray:
        path = densify(points, step_m)
        path[len(path) // 2, 2] = 127.0  # 3 m under the band, whatever the optimiser found
        return path

    monkeypatch.setattr(planner_module, "smooth_path", dipping)
    options = {"particles": 20, "iterations": 5, "nodes": 3}
    repaired = plan(flat, PlanOptions(**options))  # type: ignore[arg-type]
    assert repaired.feasible and repaired.altitude_repair_m == pytest.approx(3.5)
    faithful = plan(flat, PlanOptions(paper_faithful=True, **options))  # type: ignore[arg-type]
    assert not faithful.feasible and faithful.altitude_repair_m == 0.0
    assert "below min_agl_m" in faithful.reasons[0]


@pytest.fixture(scope="module")
def overflown() -> PlanningProblem:
    """The flat grid with a threat across the line whose top (180 m AMSL) can be overflown:
    clear above top + D = 182 m, inside the band [130, 220] m AMSL."""
    threat = {"x_m": 1000.0, "y_m": 1000.0, "radius_m": 200.0, "top_m": 180.0}
    return problem_from(scenario_data(threats=[threat]))


def test_a_spline_sagging_under_an_overflown_top_is_lifted(overflown: PlanningProblem) -> None:
    # Nodes above top + D, but the flown curve sags 3 m under it over the threat (the
    # optimiser rates a segment clear from its ends, the dense path is what is flown).
    path = _line(179.0)
    path[:, 2] = np.where(np.abs(path[:, 0] - 1000.0) < 300.0, 179.0, 190.0)
    check = PathChecker(overflown).check(path)
    assert not check.feasible and "collision zone of threats[0]" in check.reasons[0]
    repaired = repair_altitude(overflown, path, max_change_m=9.0)
    assert repaired is not None
    fixed, change_m = repaired
    assert change_m == pytest.approx(3.5)  # to 0.5 m above top + D
    np.testing.assert_array_equal(fixed[:, :2], path[:, :2])
    assert PathChecker(overflown).check(fixed).feasible
    assert repair_altitude(overflown, path, max_change_m=3.0) is None  # beyond the limit


def test_an_overflight_at_top_plus_d_within_rounding_is_clear(overflown: PlanningProblem) -> None:
    path = _line(182.0)
    path[:, 2] = 182.0 - 1e-4  # float32 nodes round the altitude by about a tenth of a mm
    assert PathChecker(overflown).check(path).feasible


def test_the_planner_refines_the_nodes_when_the_path_fails(
    flat: PlanningProblem, monkeypatch: pytest.MonkeyPatch
) -> None:
    import gcs_planner.planning.planner as planner_module

    def failing_with_3_nodes(points: np.ndarray, step_m: float, kind: str = "cubic") -> np.ndarray:
        path = densify(points, step_m)
        if len(points) == 5:  # start, 3 nodes, goal: 50 m under the band, beyond repair
            path[len(path) // 2, 2] = 80.0
        return path

    monkeypatch.setattr(planner_module, "smooth_path", failing_with_3_nodes)
    options = {"particles": 20, "iterations": 5, "nodes": 3}
    refined = plan(flat, PlanOptions(**options))  # type: ignore[arg-type]
    assert refined.feasible and refined.nodes == 6 and refined.nodes_local.shape == (6, 3)
    assert refined.retried and [a.nodes for a in refined.attempts] == [3, 6]
    first, second = refined.attempts
    assert not first.feasible and "with 3 nodes is infeasible" in first.retry_reason
    assert first.violation_m > 0 and second.feasible and second.violation_m == 0.0
    direct = plan(flat, PlanOptions(**{**options, "nodes": 6}))  # type: ignore[arg-type]
    np.testing.assert_array_equal(refined.path_local, direct.path_local)
    assert second.cost == direct.attempts[0].cost
    assert refined.evaluations > direct.evaluations  # both runs are counted
    assert not direct.retried and direct.attempts[0].retry_reason == ""
    faithful = plan(flat, PlanOptions(paper_faithful=True, **options))  # type: ignore[arg-type]
    assert not faithful.feasible and faithful.nodes == 3 and not faithful.retried


def test_a_worse_retry_is_not_kept(flat: PlanningProblem, monkeypatch: pytest.MonkeyPatch) -> None:
    """Both runs infeasible: the result is the run with the lower cost, whichever it was."""
    import gcs_planner.planning.planner as planner_module

    def always_failing(points: np.ndarray, step_m: float, kind: str = "cubic") -> np.ndarray:
        path = densify(points, step_m)
        path[len(path) // 2, 2] = 80.0  # 50 m under the band, beyond repair
        return path

    monkeypatch.setattr(planner_module, "smooth_path", always_failing)
    options = {"particles": 20, "iterations": 5, "nodes": 3}
    kept = plan(flat, PlanOptions(**options))  # type: ignore[arg-type]
    assert not kept.feasible and kept.retried
    costs = [attempt.cost for attempt in kept.attempts]
    assert kept.cost is not None and kept.cost.total == min(costs)
    assert kept.nodes == kept.attempts[int(np.argmin(costs))].nodes
    # Three nodes fly the flat line more cheaply than six: the first run is the better one.
    assert kept.nodes == 3 and costs[0] < costs[1]


def test_a_leg_that_dips_between_samples_over_a_crest_is_lifted() -> None:
    """Every sample is inside the band, but the leg between the two samples either side of a
    knife ridge's crest passes 4 m too low over it: both its ends are lifted by that much."""
    grid = np.zeros((5, 5))
    grid[:, 2] = 100.0  # 30 m cells, the crest along x = 60 m
    uav = {"diameter_m": 2.0, "danger_margin_m": 10.0, "min_agl_m": 30.0, "max_agl_m": 200.0}
    problem = problem_from(
        scenario_data(
            terrain={"grid_m": grid.tolist(), "cell_size_m": 30.0},
            start={"x_m": 0.0, "y_m": 60.0, "agl_m": 140.0},
            goal={"x_m": 120.0, "y_m": 60.0, "agl_m": 140.0},
            uav=uav,
        )
    )
    x = np.array([0.0, 25.0, 50.0, 70.0, 95.0, 120.0])  # no sample on the crest
    ground = problem.terrain.height_at(x, np.full(6, 60.0))
    path = np.column_stack([x, np.full(6, 60.0), np.maximum(ground + 40.0, 126.0)])
    assert ((path[:, 2] - ground) >= problem.min_agl_m).all()
    check = PathChecker(problem).check(path)
    assert not check.feasible and check.min_agl_m == pytest.approx(26.0)
    repaired = repair_altitude(problem, path, max_change_m=17.0)
    assert repaired is not None
    fixed, change_m = repaired
    assert change_m == pytest.approx(4.5)  # 4 m under the band, and 0.5 m inside it
    lifted = np.flatnonzero(fixed[:, 2] != path[:, 2])
    assert lifted.tolist() == [2, 3]  # the two ends of the leg over the crest
    assert PathChecker(problem).check(fixed).feasible
