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
