"""The planner's defaults and limits (the one source the CLI, the service's models and
`PlanOptions` use), and the built-in demo scenario: the bundled real USGS DEM (Jacksboro fault)
with six threats that block the straight line between start and goal while leaving detours
open."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # scenario.py reads the grid limit from here
    from gcs_planner.planning.scenario import Scenario

# The paper's budget (Table 1) and the product's default path size and seed.
PARTICLES = 500
ITERATIONS = 200
NODES = 20
SEED = 1
# What a plan may ask for: at least one particle, iteration and free node; a seed that numpy and
# JSON readers alike keep exactly.
MIN_PARTICLES = 1
MIN_ITERATIONS = 1
MIN_NODES = 1
MIN_SEED = 0
MAX_SEED = 2**32 - 1
# Largest terrain grid (cells) a scenario may use unless a setting says otherwise
# (`--max-cells`, GCS_PLANNER_MAX_GRID_CELLS); a synthetic terrain's rows and columns are
# bounded so that it always fits.
MAX_GRID_CELLS = 4_000_000
MAX_SYNTHETIC_SIDE = 2_000  # 2000 x 2000 = MAX_GRID_CELLS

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
        "rally": [
            {"x_m": 21900.0, "y_m": 3300.0, "agl_m": 80.0},
            {"x_m": 27300.0, "y_m": 20200.0, "agl_m": 80.0},
        ],
    }


def demo_scenario() -> Scenario:
    """The demo scenario over `{"builtin": "jacksboro"}`, usable without any file."""
    from gcs_planner.planning.scenario import Scenario

    return Scenario.model_validate(demo_scenario_data())
