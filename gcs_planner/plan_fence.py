"""A plan's geofence and rally points: the core's local fence in WGS84, as report fields and
as the MAVLink item lists (`mission_type` FENCE and RALLY) the files and uploads carry.

The fence is the one `planning.fence.fence_for_path` gives for the dense path, checked against
that path; its polygon vertices and circle centres go through the scenario origin's ENU plane
to degE7. Rally points are `[lat, lon, alt above home]`, home being the mission's home (the
ground under the start, as the mission builder sets it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs_planner.planning.fence import Fence, FenceCheck, check_path_in_fence, fence_for_path
from gcs_planner.planning.problem import PlanningProblem, ScenarioLimits
from mission.builder import FloatArray, home_altitude_m
from mission.geodesy import LocalFrame, quantize_e7
from mission.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint
from mission.items import DEG_E7


@dataclass(frozen=True)
class PlanFence:
    """`fence` local (threat indices, reasons), `geofence` the same in WGS84, `check` the dense
    path against it."""

    fence: Fence
    check: FenceCheck
    geofence: GeoFence


@dataclass(frozen=True)
class PlanRally:
    home_amsl_m: float
    points: tuple[RallyPoint, ...]
    local: tuple[tuple[float, float, float], ...]  # the scenario's (x_m, y_m, agl_m)


def problem_for(scenario: Any, terrain: Any) -> PlanningProblem:
    """The scenario's planning problem, without the service's limits (it was planned)."""
    limits = ScenarioLimits(
        max_cells=max(1, terrain.rows * terrain.cols), max_threats=max(1, len(scenario.threats))
    )
    return PlanningProblem.from_scenario(scenario, terrain, limits=limits)


def plan_fence(
    scenario: Any, terrain: Any, result: Any, problem: PlanningProblem | None = None
) -> PlanFence:
    """The fence of a planned (feasible) result, checked against its dense path."""
    problem = problem or problem_for(scenario, terrain)
    path = np.asarray(result.path_local, dtype=np.float64)
    fence = fence_for_path(problem, path)
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    polygon = FencePolygon(tuple(_degrees(frame, fence.polygon_m)), inclusion=True)
    centres = np.array([[c.x_m, c.y_m] for c in fence.circles]).reshape(-1, 2)
    circles = tuple(
        FenceCircle(lat, lon, circle.radius_m, inclusion=False)
        for (lat, lon), circle in zip(_degrees(frame, centres), fence.circles, strict=True)
    )
    return PlanFence(fence, check_path_in_fence(path, fence), GeoFence((polygon,), circles))


def plan_rally(scenario: Any, terrain: Any, home_amsl_m: float | None = None) -> PlanRally:
    """The scenario's rally points, their altitude relative to the mission's home
    (`home_amsl_m`, else the home the mission builder gives a path from the start)."""
    origin = scenario.origin

    def ground(x_m: FloatArray, y_m: FloatArray) -> FloatArray:
        return np.asarray(terrain.height_at(x_m, y_m), dtype=np.float64)

    start = scenario.start
    home_m = home_amsl_m
    if home_m is None:
        home_m = home_altitude_m(start.x_m, start.y_m, origin.lat_deg, origin.lon_deg, ground)
    frame = LocalFrame(origin.lat_deg, origin.lon_deg)
    local = tuple((p.x_m, p.y_m, p.agl_m) for p in scenario.rally)
    xy = np.array([[x, y] for x, y, _ in local]).reshape(-1, 2)
    ground_m = ground(xy[:, 0], xy[:, 1]) if local else np.zeros(0)
    points = tuple(
        RallyPoint(lat, lon, round(float(g) + agl - home_m, 3))
        for (lat, lon), g, (_, _, agl) in zip(_degrees(frame, xy), ground_m, local, strict=True)
    )
    return PlanRally(home_m, points, local)


def fence_report(plan: PlanFence) -> dict[str, Any]:
    """The report's `fence`: circles, polygons, left_out, path_inside (and why not)."""
    fence, geofence = plan.fence, plan.geofence
    return {
        "circles": [
            {
                "threat": local.threat,
                "x_m": local.x_m,
                "y_m": local.y_m,
                "radius_m": local.radius_m,
                "lat_deg": circle.lat_deg,
                "lon_deg": circle.lon_deg,
            }
            for local, circle in zip(fence.circles, geofence.circles, strict=True)
        ],
        "polygons": [
            {
                "inclusion": polygon.inclusion,
                "source": fence.polygon_source,
                "vertices_m": [[float(x), float(y)] for x, y in fence.polygon_m],
                "vertices_deg": [list(vertex) for vertex in polygon.vertices_deg],
            }
            for polygon in geofence.polygons
        ],
        "left_out": [{"threat": out.threat, "reason": out.reason} for out in fence.left_out],
        "path_inside": plan.check.inside,
        "reasons": list(plan.check.reasons),
    }


def rally_report(rally: PlanRally) -> list[dict[str, Any]]:
    return [
        {
            "x_m": x_m,
            "y_m": y_m,
            "agl_m": agl_m,
            "lat_deg": point.lat_deg,
            "lon_deg": point.lon_deg,
            "alt_rel_m": point.alt_rel_m,
        }
        for (x_m, y_m, agl_m), point in zip(rally.local, rally.points, strict=True)
    ]


def _degrees(frame: LocalFrame, points_m: FloatArray) -> list[tuple[float, float]]:
    """Local `(P, 2)` points as (lat_deg, lon_deg) on the degE7 grid the items carry."""
    if len(points_m) == 0:
        return []
    lat, lon = frame.to_geodetic(points_m[:, 0], points_m[:, 1])
    lat_e7, lon_e7 = quantize_e7(lat, lon)
    return [(int(a) / DEG_E7, int(b) / DEG_E7) for a, b in zip(lat_e7, lon_e7, strict=True)]
