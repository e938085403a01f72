"""Mission exports: the planned path as `.waypoints`, `.plan`, GeoJSON and KML, and its fence
and rally points as `.waypoints` item lists (and in the `.plan`'s `geoFence`/`rallyPoints`).

The glue between the planning core and `mission/`: the core's `PathChecker` and the plan's own
fence judge the polyline the vehicle will fly, `Terrain.height_at` gives the ground, the
scenario's origin anchors the local ENU plane. A dense path outside its own fence is a defect
and exports nothing. The service calls `render_exports`; `gcs-planner plan` calls
`export_files`. Every failure is an `ExportError` (the callers map it to their own errors).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gcs_planner.plan_fence import PlanFence, PlanRally, plan_fence, plan_rally, problem_for
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.fence import Fence, check_path_in_fence
from gcs_planner.planning.problem import PlanningProblem
from mission.builder import FloatArray, Mission, MissionBuildError, build_mission
from mission.formats.geojson import path_geojson
from mission.formats.kml import path_kml
from mission.formats.map_points import map_points
from mission.formats.qgc_plan import VEHICLE_QUADROTOR, write_plan
from mission.formats.waypoints import write_waypoints
from mission.geodesy import LocalFrame
from mission.geofence import FenceError, fence_items, rally_items
from mission.items import MissionItem
from mission.options import MissionOptions

WAYPOINTS_NAME = "mission.waypoints"
PLAN_NAME = "mission.plan"
GEOJSON_NAME = "path.geojson"
KML_NAME = "path.kml"
FENCE_NAME = "fence.waypoints"
RALLY_NAME = "rally.waypoints"
EXPORT_NAMES = (WAYPOINTS_NAME, PLAN_NAME, GEOJSON_NAME, KML_NAME, FENCE_NAME, RALLY_NAME)


class ExportError(ValueError):
    """Nothing can be exported (no feasible path, the mission cannot be built, or a file
    cannot be written)."""


def export_files(
    scenario: Any,
    terrain: Any,
    result: Any,
    options: MissionOptions,
    outputs: Mapping[str, Path],
) -> list[Path]:
    """Write the exports named in `outputs` (export name -> path); return the paths written.

    Everything is rendered before the first file is written, so a mission that cannot be
    built leaves no file behind. A scenario without rally points gets an empty rally list (the
    header only). Raises ExportError."""
    unknown = sorted(set(outputs) - set(EXPORT_NAMES))
    if unknown:
        raise ExportError(f"unknown exports {unknown}; known: {list(EXPORT_NAMES)}")
    if not outputs:
        return []
    texts = render_exports(scenario, terrain, result, options)
    texts.setdefault(RALLY_NAME, write_waypoints([]))
    written = []
    for name, path in outputs.items():
        try:
            Path(path).write_text(texts[name], encoding="utf-8", newline="\n")
        except OSError as exc:
            raise ExportError(f"cannot write {path}: {exc.strerror or exc}") from None
        written.append(Path(path))
    return written


@dataclass(frozen=True)
class PlanExports:
    """What a feasible plan exports: the mission, its fence (which the dense path and every
    flown leg stay inside) and the rally points."""

    mission: Mission
    fence: PlanFence
    rally: PlanRally


def build_plan_exports(
    scenario: Any, terrain: Any, result: Any, options: MissionOptions
) -> PlanExports:
    """Mission, fence and rally of a feasible PlanResult; ExportError when there is none."""
    if not result.feasible:
        raise ExportError("the plan is not feasible: there is no mission to export")
    problem = problem_for(scenario, terrain)
    fence = plan_fence(scenario, terrain, result, problem)
    if not fence.check.inside:
        raise ExportError(
            "defect: the planned path breaches its own fence: " + "; ".join(fence.check.reasons)
        )
    mission = _build_mission(scenario, terrain, result, options, problem, fence.fence)
    return PlanExports(mission, fence, plan_rally(scenario, terrain, mission.home_amsl_m))


def build_mission_for(scenario: Any, terrain: Any, result: Any, options: MissionOptions) -> Mission:
    """The mission for a feasible PlanResult, checked by the core's PathChecker and against
    the plan's fence."""
    return build_plan_exports(scenario, terrain, result, options).mission


def _build_mission(
    scenario: Any,
    terrain: Any,
    result: Any,
    options: MissionOptions,
    problem: PlanningProblem,
    fence: Fence,
) -> Mission:
    checker = PathChecker(problem)

    def feasible(points: FloatArray) -> bool:
        return bool(checker.check(points).feasible) and check_path_in_fence(points, fence).inside

    def ground(x_m: FloatArray, y_m: FloatArray) -> FloatArray:
        return np.asarray(terrain.height_at(x_m, y_m), dtype=np.float64)

    try:
        return build_mission(
            np.asarray(result.path_local, dtype=np.float64),
            scenario.origin.lat_deg,
            scenario.origin.lon_deg,
            ground,
            feasible,
            options,
        )
    except MissionBuildError as exc:
        raise ExportError(str(exc)) from None


def build_items(
    scenario: Any, terrain: Any, result: Any, options: MissionOptions
) -> list[MissionItem]:
    """The mission items (home at seq 0) for a feasible PlanResult."""
    return build_mission_for(scenario, terrain, result, options).items


def render_exports(
    scenario: Any,
    terrain: Any,
    result: Any,
    options: MissionOptions,
    exports: PlanExports | None = None,
) -> dict[str, str]:
    """Export name -> text: mission.waypoints, mission.plan, path.geojson, path.kml,
    fence.waypoints, and rally.waypoints when the scenario has rally points. `exports` is
    what `build_plan_exports` gave for these arguments (built here when None)."""
    if exports is None:
        exports = build_plan_exports(scenario, terrain, result, options)
    mission = exports.mission
    try:
        fence = fence_items(exports.fence.geofence)
        rally = rally_items(exports.rally.points)
    except FenceError as exc:
        raise ExportError(f"fence or rally: {exc}") from None
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    path = np.asarray(result.path_local, dtype=np.float64)
    lat, lon = frame.to_geodetic(path[:, 0], path[:, 1])
    path_lla = np.column_stack([lat, lon, path[:, 2]])

    def ground_at_deg(lat_deg: float, lon_deg: float) -> float:
        x_m, y_m = frame.to_local(lat_deg, lon_deg)
        return float(np.asarray(terrain.height_at(np.atleast_1d(x_m), np.atleast_1d(y_m)))[0])

    points = map_points(mission.items, mission.home_amsl_m, ground_at_deg)
    speed = options.speed_m_s
    texts = {
        WAYPOINTS_NAME: write_waypoints(mission.items),
        PLAN_NAME: write_plan(
            mission.items,
            firmware_type=options.profile.firmware_type,
            vehicle_type=VEHICLE_QUADROTOR,
            cruise_speed_m_s=15.0 if speed is None else speed,
            hover_speed_m_s=5.0 if speed is None else speed,
            geofence=exports.fence.geofence,
            rally=exports.rally.points,
        ),
        GEOJSON_NAME: path_geojson(path_lla, points, name=scenario.name),
        KML_NAME: path_kml(path_lla, points, name=scenario.name),
        FENCE_NAME: write_waypoints(fence),
    }
    if rally:
        texts[RALLY_NAME] = write_waypoints(rally)
    return texts
