"""Scenario validation: every refusal names its field and carries a plan status."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.problem import PlanningProblem, ScenarioLimits
from gcs_planner.planning.scenario import (
    BuiltinTerrain,
    FileTerrain,
    GridTerrain,
    Scenario,
    StoredTerrain,
    SyntheticTerrain,
    parse_scenario,
)
from gcs_planner.planning.terrain import Terrain
from gcs_planner.terrain_io import load_terrain

from .scenarios import problem_from, scenario_data


def _refusal(data: dict[str, Any], limits: ScenarioLimits | None = None) -> ScenarioError:
    with pytest.raises(ScenarioError) as caught:
        scenario = parse_scenario(data)
        PlanningProblem.from_scenario(scenario, load_terrain(scenario.terrain, None), limits)
    return caught.value


def _with(path: str, value: Any) -> dict[str, Any]:
    data = scenario_data()
    target = data
    *parents, last = path.split(".")
    for part in parents:
        target = target[part]
    target[last] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "field", "status"),
    [
        ("start.x_m", -10.0, "start.x_m", "invalid_start"),
        ("start.y_m", 2500.0, "start.y_m", "invalid_start"),
        ("goal.x_m", 2001.0, "goal.x_m", "invalid_goal"),
        ("start.agl_m", 10.0, "start.agl_m", "invalid_start"),
        ("goal.agl_m", 500.0, "goal.agl_m", "invalid_goal"),
        ("uav.min_agl_m", 150.0, "uav.max_agl_m", "invalid_scenario"),
        ("uav.diameter_m", -1.0, "uav.diameter_m", "invalid_scenario"),
        ("uav.danger_margin_m", -5.0, "uav.danger_margin_m", "invalid_scenario"),
        ("version", 2, "version", "invalid_scenario"),
        ("name", "", "name", "invalid_scenario"),
        ("origin.lat_deg", 95.0, "origin.lat_deg", "invalid_scenario"),
        ("terrain.cell_size_m", -5.0, "terrain.cell_size_m", "invalid_scenario"),
        ("terrain.cell_size_m", [5.0, 0.0], "terrain.cell_size_m", "invalid_scenario"),
        ("terrain.grid_m", [[1.0, 2.0], [3.0]], "terrain.grid_m", "invalid_scenario"),
        ("weights.length", -1.0, "weights.length", "invalid_scenario"),
        ("start.surprise", 1, "start.surprise", "invalid_scenario"),
        ("start.x_m", float("nan"), "start.x_m", "invalid_scenario"),
        ("uav.max_agl_m", float("inf"), "uav.max_agl_m", "invalid_scenario"),
        ("weights.threat", float("inf"), "weights.threat", "invalid_scenario"),
    ],
)
def test_refusals_name_the_field(path: str, value: Any, field: str, status: str) -> None:
    error = _refusal(_with(path, value))
    assert error.field == field
    assert error.status == status
    assert str(error).startswith(f"{field}: ")


def test_threat_fields_are_indexed() -> None:
    data = scenario_data(
        threats=[
            {"x_m": 1.0, "y_m": 1.0, "radius_m": 5.0},
            {"x_m": 1.0, "y_m": 1.0, "radius_m": 5.0},
            {"x_m": 1.0, "y_m": 1.0, "radius_m": -3.0},
        ]
    )
    assert _refusal(data).field == "threats[2].radius_m"


def test_start_inside_a_collision_zone() -> None:
    data = scenario_data(threats=[{"x_m": 150.0, "y_m": 1000.0, "radius_m": 100.0}])
    error = _refusal(data)
    assert (error.field, error.status) == ("start", "invalid_start")
    assert "threats[0]" in error.reason


def test_goal_inside_a_collision_zone_but_start_above_a_low_threat() -> None:
    data = scenario_data(
        threats=[
            {"x_m": 100.0, "y_m": 1000.0, "radius_m": 50.0, "top_m": 120.0},  # start at 150 m
            {"x_m": 1900.0, "y_m": 1050.0, "radius_m": 80.0},
        ]
    )
    error = _refusal(data)
    assert (error.field, error.status) == ("goal", "invalid_goal")


def test_infinite_threat_radius_is_refused() -> None:
    data = scenario_data(threats=[{"x_m": 1.0, "y_m": 1.0, "radius_m": float("inf")}])
    error = _refusal(data)
    assert (error.field, error.reason) == ("threats[0].radius_m", "must be a finite number")


def test_unknown_terrain_kind() -> None:
    error = _refusal(scenario_data(terrain={"url": "http://example.com/dem.tif"}))
    assert error.field == "terrain" and "must be one of" in error.reason


def test_nan_cells_are_refused() -> None:
    grid = np.full((5, 5), 100.0)
    grid[2, 3] = np.nan
    scenario = parse_scenario(scenario_data())
    with pytest.raises(ScenarioError, match="no-data") as caught:
        PlanningProblem.from_scenario(scenario, Terrain(grid, 500.0, 500.0))
    assert caught.value.field == "terrain"


def test_limits_on_cells_and_threats() -> None:
    threats = [{"x_m": 500.0, "y_m": 500.0 + i, "radius_m": 10.0} for i in range(3)]
    assert _refusal(scenario_data(), ScenarioLimits(max_cells=100)).field == "terrain"
    error = _refusal(scenario_data(threats=threats), ScenarioLimits(max_threats=2))
    assert error.field == "threats" and "limit of 2" in error.reason


def test_terrain_kinds_parse() -> None:
    kinds = {
        "file": ({"file": "dem.tif", "cell_size_m": [74.5, 92.8]}, FileTerrain),
        "grid": ({"grid_m": [[0, 1], [2, 3]], "cell_size_m": 5}, GridTerrain),
        "synthetic": ({"synthetic": {"seed": 4}}, SyntheticTerrain),
        "builtin": ({"builtin": "jacksboro"}, BuiltinTerrain),
        "stored": ({"id": "abc123"}, StoredTerrain),
    }
    for terrain, kind in kinds.values():
        assert isinstance(parse_scenario(scenario_data(terrain=terrain)).terrain, kind)


def test_problem_arrays() -> None:
    threats = [{"x_m": 500.0, "y_m": 600.0, "radius_m": 40.0, "top_m": 300.0}]
    problem = problem_from(scenario_data(threats=threats))
    np.testing.assert_allclose(problem.start_m, [100.0, 1000.0, 150.0])
    np.testing.assert_allclose(problem.goal_m, [1900.0, 1000.0, 150.0])
    assert problem.collision_radius_m[0] == 42.0 and problem.danger_radius_m[0] == 62.0
    assert problem.clear_above_m[0] == 302.0
    assert problem.weights == (1.0, 1.0, 1.0, 1.0)


def test_json_schema_is_published() -> None:
    schema = Scenario.model_json_schema()
    text = json.dumps(schema)
    assert schema["additionalProperties"] is False
    for name in ("Threat", "Uav", "Weights", "FileTerrain", "SyntheticSpec", "StoredTerrain"):
        assert name in schema["$defs"]
    assert "jacksboro" in text


def test_error_pickles_with_its_fields() -> None:
    import pickle

    error = pickle.loads(pickle.dumps(ScenarioError("goal.x_m", "outside", "invalid_goal")))
    assert (error.field, error.reason, error.status) == ("goal.x_m", "outside", "invalid_goal")
