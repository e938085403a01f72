"""The scenario's fence inputs checked against its terrain and endpoints: the optional
`boundary` polygon (start and goal inside it) and the rally points (on the terrain grid).

A boundary need not be a simple polygon (inside is the even-odd rule); its vertices are finite
and bounded by the scenario model. Errors are `ScenarioError`s naming the field.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.errors import INVALID_GOAL, INVALID_START, ScenarioError
from gcs_planner.planning.polygon import points_in_polygon
from gcs_planner.planning.scenario import Scenario
from gcs_planner.planning.terrain import Terrain

FloatArray = NDArray[np.float64]
_MIN_AREA_M2 = 1e-6
# ArduPilot stores a rally point's altitude above home as an int16 of metres.
RALLY_ALT_MIN_M, RALLY_ALT_MAX_M = -(2**15), 2**15 - 1


def boundary_polygon(scenario: Scenario) -> FloatArray | None:
    """The boundary `(V, 2)`, or None; refuses one that encloses nothing or leaves out the
    start or the goal."""
    if scenario.boundary is None:
        return None
    polygon = np.array(scenario.boundary, dtype=np.float64).reshape(-1, 2)
    x, y = polygon[:, 0], polygon[:, 1]
    area_m2 = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    if not area_m2 > _MIN_AREA_M2:
        raise ScenarioError("boundary", "encloses no area (its vertices are on one line)")
    for name, point, status in (
        ("start", scenario.start, INVALID_START),
        ("goal", scenario.goal, INVALID_GOAL),
    ):
        if not points_in_polygon(np.array([[point.x_m, point.y_m]]), polygon)[0]:
            raise ScenarioError(
                "boundary",
                f"the {name} ({point.x_m:g}, {point.y_m:g}) m is outside the boundary polygon",
                status,
            )
    return polygon


def check_rally(scenario: Scenario, terrain: Terrain) -> None:
    """Rally points must lie on the terrain grid (their altitude is above its ground), and
    their altitude above home (the ground at the start) must fit an int16."""
    start = scenario.start
    home_m = float(terrain.height_at(np.array(start.x_m), np.array(start.y_m)))
    for index, point in enumerate(scenario.rally):
        for axis, value, limit in (
            ("x_m", point.x_m, terrain.width_m),
            ("y_m", point.y_m, terrain.height_m),
        ):
            if not 0.0 <= value <= limit:
                raise ScenarioError(
                    f"rally[{index}].{axis}",
                    f"{value} m is outside the terrain grid [0, {limit:.1f}] m",
                )
        ground_m = float(terrain.height_at(np.array(point.x_m), np.array(point.y_m)))
        above_home_m = ground_m + point.agl_m - home_m
        if not RALLY_ALT_MIN_M <= above_home_m <= RALLY_ALT_MAX_M:
            raise ScenarioError(
                f"rally[{index}].agl_m",
                f"{above_home_m:.0f} m above home does not fit the int16 altitude ArduPilot stores",
            )
