"""Small scenarios for the planning tests (flat or ridged inline grids, synthetic peaks)."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.terrain_io import load_terrain


def flat_grid(rows: int = 41, cols: int = 41, height_m: float = 100.0) -> list[list[float]]:
    return np.full((rows, cols), height_m).tolist()


def scenario_data(**changes: Any) -> dict[str, Any]:
    """A 2 km x 2 km flat grid (50 m cells), start west, goal east, no threats."""
    data: dict[str, Any] = {
        "version": 1,
        "name": "test",
        "origin": {"lat_deg": 10.0, "lon_deg": 20.0},
        "terrain": {"grid_m": flat_grid(), "cell_size_m": 50.0},
        "start": {"x_m": 100.0, "y_m": 1000.0, "agl_m": 50.0},
        "goal": {"x_m": 1900.0, "y_m": 1000.0, "agl_m": 50.0},
        "threats": [],
        "uav": {"diameter_m": 2.0, "danger_margin_m": 20.0, "min_agl_m": 30.0, "max_agl_m": 120.0},
        "weights": {"length": 1.0, "threat": 1.0, "altitude": 1.0, "smoothness": 1.0},
    }
    data = copy.deepcopy(data)
    data.update(changes)
    return data


def problem_from(data: dict[str, Any]) -> PlanningProblem:
    scenario = parse_scenario(data)
    return PlanningProblem.from_scenario(scenario, load_terrain(scenario.terrain, None))


def blocked_problem() -> PlanningProblem:
    """A synthetic hilly terrain with two threats across the straight line."""
    return problem_from(
        scenario_data(
            terrain={
                "synthetic": {
                    "rows": 61,
                    "cols": 61,
                    "cell_size_m": 50.0,
                    "peaks": 4,
                    "peak_height_m": [20.0, 60.0],
                    "peak_sigma_m": [200.0, 400.0],
                    "seed": 2,
                }
            },
            start={"x_m": 200.0, "y_m": 1500.0, "agl_m": 60.0},
            goal={"x_m": 2800.0, "y_m": 1500.0, "agl_m": 60.0},
            threats=[
                {"x_m": 1000.0, "y_m": 1450.0, "radius_m": 250.0},
                {"x_m": 2000.0, "y_m": 1600.0, "radius_m": 250.0},
            ],
        )
    )
