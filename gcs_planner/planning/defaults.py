"""The built-in demo scenario: the bundled real USGS DEM (Jacksboro fault) with six threats that
block the straight line between start and goal while leaving detours open."""

from __future__ import annotations

from typing import Any

from gcs_planner.planning.scenario import Scenario

# matplotlib's jacksboro_fault_dem.npz: south-west cell centre (ymax/xmin of its header keys).
JACKSBORO_ORIGIN = {"lat_deg": 36.44625, "lon_deg": -84.41375}


def demo_scenario_data() -> dict[str, Any]:
    """The demo scenario as the JSON object that examples/jacksboro.json holds."""
    return {
        "version": 1,
        "name": "jacksboro-demo",
        "origin": dict(JACKSBORO_ORIGIN),
        "terrain": {"builtin": "jacksboro"},
        "start": {"x_m": 21500.0, "y_m": 2500.0, "agl_m": 120.0},
        "goal": {"x_m": 27500.0, "y_m": 21000.0, "agl_m": 120.0},
        "threats": [
            {"x_m": 23200.0, "y_m": 7200.0, "radius_m": 1100.0, "top_m": None},
            {"x_m": 25400.0, "y_m": 9600.0, "radius_m": 900.0, "top_m": None},
            {"x_m": 24300.0, "y_m": 12300.0, "radius_m": 1200.0, "top_m": None},
            {"x_m": 26400.0, "y_m": 15200.0, "radius_m": 1000.0, "top_m": None},
            {"x_m": 24600.0, "y_m": 17200.0, "radius_m": 800.0, "top_m": None},
            {"x_m": 27000.0, "y_m": 18600.0, "radius_m": 700.0, "top_m": 650.0},
        ],
        "uav": {"diameter_m": 2.0, "danger_margin_m": 150.0, "min_agl_m": 60.0, "max_agl_m": 350.0},
        "weights": {"length": 1.0, "threat": 1.0, "altitude": 1.0, "smoothness": 1.0},
    }


def demo_scenario() -> Scenario:
    """The demo scenario over `{"builtin": "jacksboro"}`, usable without any file."""
    return Scenario.model_validate(demo_scenario_data())
