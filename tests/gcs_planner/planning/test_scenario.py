"""Scenario validation: every refusal names its field and carries a plan status."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem, ScenarioLimits
from gcs_planner.planning.scenario import (
    COORDINATE_LIMIT_M,
    MAX_ALTITUDE_M,
    MAX_CELL_SIZE_M,
    MAX_RADIUS_M,
    MAX_UAV_DIAMETER_M,
    MAX_WEIGHT,
    MIN_ALTITUDE_M,
    MIN_CELL_SIZE_M,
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
        ("terrain.cell_size_m", [5.0, 0.0], "terrain.cell_size_m[1]", "invalid_scenario"),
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


def _number_nodes(node: Any, path: str = "") -> Any:
    """(path, schema) of every number or integer in a JSON Schema that is not a constant."""
    if isinstance(node, dict):
        if node.get("type") in ("number", "integer") and "const" not in node:
            yield path, node
        for key, value in node.items():
            yield from _number_nodes(value, f"{path}/{key}")
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _number_nodes(value, f"{path}/{index}")


def test_every_number_in_the_published_schema_is_bounded() -> None:
    nodes = list(_number_nodes(Scenario.model_json_schema()))
    assert len(nodes) > 20
    unbounded = [
        path
        for path, node in nodes
        if not ({"minimum", "exclusiveMinimum"} & set(node))
        or not ({"maximum", "exclusiveMaximum"} & set(node))
    ]
    assert unbounded == []


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        ("start.x_m", 1e308, "start.x_m"),
        ("goal.y_m", -1e308, "goal.y_m"),
        ("start.agl_m", 1e308, "start.agl_m"),
        ("terrain.cell_size_m", 1e-300, "terrain.cell_size_m"),
        ("terrain.cell_size_m", 1e308, "terrain.cell_size_m"),
        ("uav.max_agl_m", 1e308, "uav.max_agl_m"),
        ("uav.diameter_m", 1e308, "uav.diameter_m"),
        ("weights.smoothness", 1e308, "weights.smoothness"),
    ],
)
def test_absurd_magnitudes_are_refused_by_the_schema(path: str, value: Any, field: str) -> None:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(_with(path, value))
    assert caught.value.field == field
    assert "Input should be" in caught.value.reason


def test_absurd_terrain_magnitudes_are_refused_by_the_schema() -> None:
    synthetic = {"rows": 5, "cols": 5, "cell_size_m": 10.0, "base_m": 1e308}
    error = _refusal(scenario_data(terrain={"synthetic": synthetic}))
    assert error.field == "terrain.synthetic.base_m"
    data = scenario_data()
    data["terrain"]["grid_m"][3][4] = 1e308
    assert _refusal(data).field == "terrain.grid_m[3][4]"
    data = scenario_data(threats=[{"x_m": 1.0, "y_m": 1.0, "radius_m": 5.0, "top_m": 1e308}])
    assert _refusal(data).field == "threats[0].top_m"


def _at(low: float, high: float) -> st.SearchStrategy[float]:
    """A number in [low, high], often exactly at a bound."""
    return st.one_of(
        st.sampled_from([low, high]), st.floats(low, high, allow_nan=False, allow_infinity=False)
    )


@st.composite
def extreme_scenarios(draw: st.DrawFn) -> dict[str, Any]:
    """Scenarios with every number drawn up to its published bounds; start and goal often on
    the (small, synthetic) terrain so that the planner runs.

    Climbs (AGL band, peaks) stay within 2000 cells: the verified path is sampled every half
    cell along its length, so a 50 km climb over 1 cm cells is millions of samples (slow, not
    wrong)."""
    cell_m = draw(_at(MIN_CELL_SIZE_M, MAX_CELL_SIZE_M))
    side = draw(st.integers(2, 6))
    extent_m = (side - 1) * cell_m
    climb_m = min(MAX_ALTITUDE_M / 2, max(2.0, 2000.0 * cell_m))
    low_agl = draw(_at(0.0, MAX_ALTITUDE_M / 2))
    high_agl = draw(_at(low_agl + 1.0, low_agl + climb_m))

    def position() -> float:
        if draw(st.integers(0, 9)) == 0:  # now and then anywhere within the bounds
            return draw(_at(-COORDINATE_LIMIT_M, COORDINATE_LIMIT_M))
        return draw(st.floats(0.0, 1.0)) * extent_m

    def endpoint() -> dict[str, float]:
        return {"x_m": position(), "y_m": position(), "agl_m": draw(_at(low_agl, high_agl))}

    threats = [
        {
            "x_m": position(),
            "y_m": position(),
            "radius_m": draw(_at(MIN_CELL_SIZE_M, MAX_RADIUS_M)),
            "top_m": draw(st.one_of(st.none(), _at(MIN_ALTITUDE_M, MAX_ALTITUDE_M))),
        }
        for _ in range(draw(st.integers(0, 2)))
    ]
    base_m = draw(_at(MIN_ALTITUDE_M, MAX_ALTITUDE_M / 2))
    return scenario_data(
        terrain={
            "synthetic": {
                "rows": side,
                "cols": side,
                "cell_size_m": cell_m,
                "base_m": base_m,
                "peaks": draw(st.integers(0, 2)),
                "peak_height_m": [0.0, draw(_at(0.0, climb_m))],
                "peak_sigma_m": [MIN_CELL_SIZE_M, draw(_at(MIN_CELL_SIZE_M, MAX_RADIUS_M))],
            }
        },
        start=endpoint(),
        goal=endpoint(),
        threats=threats,
        uav={
            "diameter_m": draw(_at(0.0, MAX_UAV_DIAMETER_M)),
            "danger_margin_m": draw(_at(0.0, MAX_RADIUS_M)),
            "min_agl_m": low_agl,
            "max_agl_m": high_agl,
        },
        weights={
            name: draw(_at(0.0, MAX_WEIGHT))
            for name in ("length", "threat", "altitude", "smoothness")
        },
    )


@settings(max_examples=40, deadline=None)
@given(extreme_scenarios())
def test_numbers_within_the_bounds_never_break_the_planner(data: dict[str, Any]) -> None:
    """Whatever the schema accepts either is refused with a ScenarioError naming a field, or
    plans (a tiny budget) without any other exception: no overflow, no bad index."""
    try:
        problem = problem_from(data)
    except ScenarioError as error:
        assert error.field and error.reason
        return
    options = PlanOptions(algorithm="ipso", particles=6, iterations=2, nodes=2, seed=1)
    result = plan(problem, options)
    assert result.status in {"feasible", "infeasible"}


def test_envelope_blocks_wider_than_the_grid_do_not_pad_it() -> None:
    """A 6 x 6 grid of 1 cm cells under a 60 km climb asked for 136 362-cell envelope blocks,
    padded to 136 362 x 136 362 cells (139 GiB): the planner failed with MemoryError."""
    from gcs_planner.planning.envelope import TerrainEnvelope

    terrain = Terrain(np.full((6, 6), 50_000.0), MIN_CELL_SIZE_M, MIN_CELL_SIZE_M)
    envelope = TerrainEnvelope.build(terrain, 136_362)
    assert envelope.levels >= 1 and int(envelope.block_rows[-1]) == 1
    assert envelope.high.size <= 4 * 36
