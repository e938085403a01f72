"""A validated planning problem: the scenario as arrays in the local frame.

Everything the issue asks to refuse is refused here (or in the scenario models) with a
`ScenarioError` naming the field and carrying the plan status it maps to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.boundary import boundary_polygon, check_rally
from gcs_planner.planning.defaults import MAX_GRID_CELLS
from gcs_planner.planning.errors import (
    INVALID_GOAL,
    INVALID_SCENARIO,
    INVALID_START,
    ScenarioError,
)
from gcs_planner.planning.scenario import Endpoint, Scenario
from gcs_planner.planning.terrain import Terrain

FloatArray = NDArray[np.float64]
_SAME_POSITION_M = 1e-3  # start and goal closer than this horizontally are one position


@dataclass(frozen=True)
class ScenarioLimits:
    """What one scenario may ask of the planner (the service lowers these)."""

    max_cells: int = MAX_GRID_CELLS
    max_threats: int = 100


def check_limits(scenario: Scenario, terrain: Terrain, limits: ScenarioLimits) -> None:
    """Refuse terrains and threat lists beyond the limits, and terrain with no-data cells."""
    cells = terrain.rows * terrain.cols
    if cells > limits.max_cells:
        raise ScenarioError(
            "terrain", f"{terrain.rows} x {terrain.cols} = {cells} cells exceeds {limits.max_cells}"
        )
    if len(scenario.threats) > limits.max_threats:
        raise ScenarioError(
            "threats", f"{len(scenario.threats)} threats exceeds the limit of {limits.max_threats}"
        )
    bad = ~np.isfinite(terrain.elevation_m)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ScenarioError(
            "terrain",
            f"{int(bad.sum())} no-data or NaN cells (first at row {row}, col {col})",
        )


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class PlanningProblem:
    """Start/goal as [x_m, y_m, alt_amsl_m]; threats as arrays of shape (K,)."""

    name: str
    terrain: Terrain
    start_m: FloatArray
    goal_m: FloatArray
    threat_x_m: FloatArray
    threat_y_m: FloatArray
    threat_radius_m: FloatArray
    threat_top_m: FloatArray  # +inf for threats of unbounded height
    diameter_m: float
    danger_margin_m: float
    min_agl_m: float
    max_agl_m: float
    weights: tuple[float, float, float, float]  # length, threat, altitude, smoothness
    max_climb_deg: float | None = None  # steepest climbing leg (None: no limit)
    max_descent_deg: float | None = None  # steepest descending leg (None: no limit)
    boundary_m: FloatArray | None = None  # (V, 2) polygon the path must stay in (None: the grid)

    @property
    def n_threats(self) -> int:
        return int(self.threat_x_m.size)

    @property
    def collision_radius_m(self) -> FloatArray:
        """R_k + D: inside is infeasible."""
        result: FloatArray = self.threat_radius_m + self.diameter_m
        return result

    @property
    def danger_radius_m(self) -> FloatArray:
        """R_k + D + S: between collision and danger radius costs (R_k + D + S) - d."""
        result: FloatArray = self.threat_radius_m + self.diameter_m + self.danger_margin_m
        return result

    @property
    def clear_above_m(self) -> FloatArray:
        """Altitude (AMSL) above which a threat is clear: top + D (+inf when unbounded)."""
        result: FloatArray = self.threat_top_m + self.diameter_m
        return result

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, terrain: Terrain, limits: ScenarioLimits | None = None
    ) -> PlanningProblem:
        check_limits(scenario, terrain, limits or ScenarioLimits())
        _check_finite(scenario)
        uav = scenario.uav
        if uav.min_agl_m >= uav.max_agl_m:
            raise ScenarioError("uav.max_agl_m", "must be above min_agl_m")
        threats = scenario.threats
        problem = cls(
            name=scenario.name,
            terrain=terrain,
            start_m=_endpoint(scenario.start, terrain, "start", INVALID_START),
            goal_m=_endpoint(scenario.goal, terrain, "goal", INVALID_GOAL),
            threat_x_m=np.array([t.x_m for t in threats], dtype=np.float64),
            threat_y_m=np.array([t.y_m for t in threats], dtype=np.float64),
            threat_radius_m=np.array([t.radius_m for t in threats], dtype=np.float64),
            threat_top_m=np.array(
                [np.inf if t.top_m is None else t.top_m for t in threats], dtype=np.float64
            ),
            diameter_m=uav.diameter_m,
            danger_margin_m=uav.danger_margin_m,
            min_agl_m=uav.min_agl_m,
            max_agl_m=uav.max_agl_m,
            weights=(
                scenario.weights.length,
                scenario.weights.threat,
                scenario.weights.altitude,
                scenario.weights.smoothness,
            ),
            max_climb_deg=uav.max_climb_deg,
            max_descent_deg=uav.max_descent_deg,
            boundary_m=boundary_polygon(scenario),
        )
        for index, radius in enumerate(problem.threat_radius_m):
            if not radius > 0:
                raise ScenarioError(f"threats[{index}].radius_m", "must be positive")
        for name, point, agl_m, status in (
            ("start", problem.start_m, scenario.start.agl_m, INVALID_START),
            ("goal", problem.goal_m, scenario.goal.agl_m, INVALID_GOAL),
        ):
            if not uav.min_agl_m <= agl_m <= uav.max_agl_m:
                raise ScenarioError(
                    f"{name}.agl_m",
                    f"{agl_m} m is outside the AGL band [{uav.min_agl_m}, {uav.max_agl_m}] m",
                    status,
                )
            problem._check_clear(name, point, status)
        if not scenario.loiter:
            _check_distinct(scenario.start, scenario.goal)
        check_rally(scenario, terrain)
        return problem

    def _check_clear(self, name: str, point: FloatArray, status: str) -> None:
        distance_m = np.hypot(self.threat_x_m - point[0], self.threat_y_m - point[1])
        inside = (distance_m < self.collision_radius_m) & (point[2] < self.clear_above_m)
        if inside.any():
            index = int(np.argmax(inside))
            raise ScenarioError(
                name,
                f"inside the collision zone of threats[{index}] ({distance_m[index]:.1f} m from "
                f"its centre, collision radius {self.collision_radius_m[index]:.1f} m)",
                status,
            )


def _check_finite(scenario: Scenario) -> None:
    """NaN and infinities (which Python's JSON reader accepts) are refused, naming the field."""
    groups: list[tuple[str, Any]] = [
        ("origin", scenario.origin),
        ("start", scenario.start),
        ("goal", scenario.goal),
        ("uav", scenario.uav),
        ("weights", scenario.weights),
    ]
    groups += [(f"threats[{i}]", threat) for i, threat in enumerate(scenario.threats)]
    for prefix, model in groups:
        for name, value in model.model_dump().items():
            if isinstance(value, float) and not math.isfinite(value):
                raise ScenarioError(f"{prefix}.{name}", "must be a finite number")


def _check_distinct(start: Endpoint, goal: Endpoint) -> None:
    """A goal at the start's position has no route to plan unless a loiter is asked for."""
    if math.hypot(goal.x_m - start.x_m, goal.y_m - start.y_m) < _SAME_POSITION_M:
        raise ScenarioError(
            "goal",
            f'is at the start\'s position ({goal.x_m:g}, {goal.y_m:g}) m; set "loiter": true '
            "to plan a loop back to the start",
            INVALID_GOAL,
        )


def _endpoint(point: Endpoint, terrain: Terrain, name: str, status: str) -> FloatArray:
    extents = (("x_m", point.x_m, terrain.width_m), ("y_m", point.y_m, terrain.height_m))
    for axis, value, limit in extents:
        if not 0.0 <= value <= limit:
            reason = f"{value} m is outside the terrain grid [0, {limit:.1f}] m"
            raise ScenarioError(f"{name}.{axis}", reason, status)
    ground_m = float(terrain.height_at(np.array(point.x_m), np.array(point.y_m)))
    return np.array([point.x_m, point.y_m, ground_m + point.agl_m], dtype=np.float64)


__all__ = ["INVALID_SCENARIO", "PlanningProblem", "ScenarioLimits", "check_limits"]
