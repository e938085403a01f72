"""Mission exports: the planned path as `.waypoints`, `.plan`, GeoJSON and KML.

The glue between the planning core and `mission/`: the core's `PathChecker` judges the
polyline the vehicle will fly, `Terrain.height_at` gives the ground, the scenario's origin
anchors the local ENU plane. `gcs-planner plan` adds the options with `add_export_arguments`
and calls `write_exports`; the service calls `render_exports`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from gcs_planner.cli.errors import BadInputError
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.problem import PlanningProblem, ScenarioLimits
from mission.builder import FloatArray, Mission, MissionBuildError, build_mission
from mission.formats.geojson import path_geojson
from mission.formats.kml import path_kml
from mission.formats.map_points import map_points
from mission.formats.qgc_plan import VEHICLE_QUADROTOR, write_plan
from mission.formats.waypoints import write_waypoints
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.options import DEFAULT_MAX_ITEMS, EndAction, MissionOptions, MissionOptionsError

WAYPOINTS_NAME = "mission.waypoints"
PLAN_NAME = "mission.plan"
GEOJSON_NAME = "path.geojson"
KML_NAME = "path.kml"
# CLI option destination -> export name
_OUTPUTS = {
    "waypoints": WAYPOINTS_NAME,
    "qgc_plan": PLAN_NAME,
    "geojson": GEOJSON_NAME,
    "kml": KML_NAME,
}


class ExportError(ValueError):
    """Nothing can be exported (no feasible path, or the mission cannot be built)."""


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --waypoints/--qgc-plan/--geojson/--kml and the mission options to `plan`."""
    group = parser.add_argument_group("mission exports (written only for a feasible path)")
    group.add_argument("--waypoints", type=Path, metavar="OUT.waypoints", help="QGC WPL 110")
    group.add_argument("--qgc-plan", type=Path, metavar="OUT.plan", help="QGroundControl .plan")
    group.add_argument("--geojson", type=Path, metavar="OUT.geojson", help="path + waypoints")
    group.add_argument("--kml", type=Path, metavar="OUT.kml", help="path + waypoints (KML)")
    group.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot")
    group.add_argument(
        "--alt-frame",
        choices=("relative", "amsl", "terrain"),
        default=None,
        help="altitude frame of the items (default: the autopilot's, relative)",
    )
    group.add_argument(
        "--speed-m-s", type=float, default=None, help="cruise speed (a DO_CHANGE_SPEED item)"
    )
    group.add_argument("--end", choices=[a.value for a in EndAction], default=EndAction.RTL.value)
    group.add_argument(
        "--tolerance-m",
        type=float,
        default=5.0,
        help="how far the flown polyline may be from the smooth path (default 5)",
    )
    group.add_argument("--acceptance-radius-m", type=float, default=2.0)
    group.add_argument("--max-items", type=int, default=DEFAULT_MAX_ITEMS)


def mission_options_from_args(args: argparse.Namespace) -> MissionOptions:
    """The MissionOptions the parsed arguments ask for; BadInputError naming the option."""
    try:
        return MissionOptions(
            autopilot=args.autopilot,
            alt_frame=args.alt_frame,
            speed_m_s=args.speed_m_s,
            acceptance_radius_m=args.acceptance_radius_m,
            end=args.end,
            tolerance_m=args.tolerance_m,
            max_items=args.max_items,
        )
    except MissionOptionsError as exc:
        option = "--" + exc.field.replace("_", "-")
        raise BadInputError(f"{option}: {exc.reason}") from None


def requested_outputs(args: argparse.Namespace) -> dict[str, Path]:
    """Export name -> path for the export options given on the command line."""
    return {
        name: Path(getattr(args, dest))
        for dest, name in _OUTPUTS.items()
        if getattr(args, dest, None) is not None
    }


def write_exports(args: argparse.Namespace, scenario: Any, terrain: Any, result: Any) -> list[Path]:
    """Write the files the export options ask for; return their paths (none if infeasible)."""
    outputs = requested_outputs(args)
    if not outputs:
        return []
    options = mission_options_from_args(args)
    if not result.feasible:
        print("gcs-planner: no feasible path: no mission files written", file=sys.stderr)
        return []
    try:
        texts = render_exports(scenario, terrain, result, options)
    except ExportError as exc:
        raise BadInputError(f"cannot build the mission: {exc}") from None
    written = []
    for name, path in outputs.items():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(texts[name], encoding="utf-8", newline="\n")
        except OSError as exc:
            raise BadInputError(f"cannot write {path}: {exc.strerror or exc}") from None
        written.append(path)
    return written


def build_mission_for(scenario: Any, terrain: Any, result: Any, options: MissionOptions) -> Mission:
    """The mission for a feasible PlanResult, checked by the core's PathChecker."""
    if not result.feasible:
        raise ExportError("the plan is not feasible: there is no mission to export")
    limits = ScenarioLimits(
        max_cells=max(1, terrain.rows * terrain.cols), max_threats=len(scenario.threats)
    )
    checker = PathChecker(PlanningProblem.from_scenario(scenario, terrain, limits=limits))

    def feasible(points: FloatArray) -> bool:
        return bool(checker.check(points).feasible)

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
    scenario: Any, terrain: Any, result: Any, options: MissionOptions
) -> dict[str, str]:
    """Export name -> text: mission.waypoints, mission.plan, path.geojson, path.kml."""
    mission = build_mission_for(scenario, terrain, result, options)
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    path = np.asarray(result.path_local, dtype=np.float64)
    lat, lon = frame.to_geodetic(path[:, 0], path[:, 1])
    path_lla = np.column_stack([lat, lon, path[:, 2]])

    def ground_at_deg(lat_deg: float, lon_deg: float) -> float:
        x_m, y_m = frame.to_local(lat_deg, lon_deg)
        return float(np.asarray(terrain.height_at(np.atleast_1d(x_m), np.atleast_1d(y_m)))[0])

    points = map_points(mission.items, mission.home_amsl_m, ground_at_deg)
    speed = options.speed_m_s
    return {
        WAYPOINTS_NAME: write_waypoints(mission.items),
        PLAN_NAME: write_plan(
            mission.items,
            firmware_type=options.profile.firmware_type,
            vehicle_type=VEHICLE_QUADROTOR,
            cruise_speed_m_s=15.0 if speed is None else speed,
            hover_speed_m_s=5.0 if speed is None else speed,
        ),
        GEOJSON_NAME: path_geojson(path_lla, points, name=scenario.name),
        KML_NAME: path_kml(path_lla, points, name=scenario.name),
    }
