"""`plan`'s mission export options: parsing them, checking them, writing the files.

The exports themselves are the core's (`gcs_planner.exports`, imported only when a plan writes
one); this module turns options into `MissionOptions` and `ExportError` into bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs_planner.cli.arguments import choice
from gcs_planner.cli.choices import ALT_FRAMES, AUTOPILOTS, END_ACTIONS
from gcs_planner.cli.errors import BadInputError
from gcs_planner.cli.outputs import OutputSpec

if TYPE_CHECKING:
    from mission.options import MissionOptions

DEFAULT_MAX_ITEMS = 700  # mission.options.DEFAULT_MAX_ITEMS (checked by the tests)
# option destination -> (its output spec, the export's name in gcs_planner.exports)
EXPORTS: dict[str, tuple[OutputSpec, str]] = {
    "waypoints": (
        OutputSpec("--waypoints", (".waypoints", ".txt", ".mission")),
        "mission.waypoints",
    ),
    "qgc_plan": (OutputSpec("--qgc-plan", (".plan",)), "mission.plan"),
    "geojson": (OutputSpec("--geojson", (".geojson", ".json")), "path.geojson"),
    "kml": (OutputSpec("--kml", (".kml",)), "path.kml"),
    "fence": (OutputSpec("--fence", (".waypoints", ".txt")), "fence.waypoints"),
    "rally": (OutputSpec("--rally", (".waypoints", ".txt")), "rally.waypoints"),
}


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --waypoints/--qgc-plan/--geojson/--kml/--fence/--rally and the mission options to
    `plan`."""
    group = parser.add_argument_group("mission exports (written only for a feasible path)")
    group.add_argument(
        "--waypoints", type=Path, metavar="OUT.waypoints", help="the mission as QGC WPL 110 text"
    )
    group.add_argument(
        "--qgc-plan", type=Path, metavar="OUT.plan", help="the mission as a QGroundControl .plan"
    )
    group.add_argument(
        "--geojson", type=Path, metavar="OUT.geojson", help="the path and waypoints as GeoJSON"
    )
    group.add_argument("--kml", type=Path, metavar="OUT.kml", help="the path and waypoints as KML")
    group.add_argument(
        "--fence",
        type=Path,
        metavar="OUT.waypoints",
        help="the plan's geofence as QGC WPL 110 items (MAVProxy: fence load)",
    )
    group.add_argument(
        "--rally",
        type=Path,
        metavar="OUT.waypoints",
        help="the scenario's rally points as QGC WPL 110 items (MAVProxy: rally load)",
    )
    group.add_argument(
        "--autopilot",
        type=choice,
        choices=AUTOPILOTS,
        default="ardupilot",
        help="the firmware the mission is for (frames, items it accepts)",
    )
    group.add_argument(
        "--alt-frame",
        type=choice,
        choices=ALT_FRAMES,
        default=None,
        help="altitude frame of the items (default: the autopilot's, relative)",
    )
    group.add_argument(
        "--speed-m-s",
        type=float,
        default=None,
        help="cruise speed, as a DO_CHANGE_SPEED item (default: none, the vehicle's own)",
    )
    group.add_argument(
        "--end",
        type=choice,
        choices=END_ACTIONS,
        default="rtl",
        help="what the vehicle does at the goal: return to launch, land there, or nothing",
    )
    group.add_argument(
        "--tolerance-m",
        type=float,
        default=5.0,
        help="how far the flown polyline may be from the smooth path",
    )
    group.add_argument(
        "--acceptance-radius-m",
        type=float,
        default=2.0,
        help="waypoint acceptance radius (NAV_WAYPOINT param2)",
    )
    group.add_argument(
        "--max-items",
        type=int,
        default=DEFAULT_MAX_ITEMS,
        help="most mission items, home included (the vehicle's capacity)",
    )


def export_outputs(args: argparse.Namespace) -> dict[OutputSpec, Path | None]:
    return {spec: getattr(args, dest, None) for dest, (spec, _) in EXPORTS.items()}


def mission_options_from_args(args: argparse.Namespace) -> MissionOptions:
    """The MissionOptions the parsed arguments ask for; BadInputError naming the option."""
    from mission.options import MissionOptions, MissionOptionsError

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


def write_exports(args: argparse.Namespace, scenario: Any, terrain: Any, result: Any) -> list[Path]:
    """Write the files the export options ask for; return their paths (none if infeasible)."""
    outputs = {name: path for path, name in _requested(args)}
    if not outputs:
        return []
    options = mission_options_from_args(args)
    if not result.feasible:
        print("gcs-planner: no feasible path: no mission files written", file=sys.stderr)
        return []
    from gcs_planner.exports import ExportError, export_files

    try:
        return export_files(scenario, terrain, result, options, outputs)
    except ExportError as exc:
        raise BadInputError(f"cannot export the mission: {exc}") from None


def _requested(args: argparse.Namespace) -> list[tuple[Path, str]]:
    return [
        (Path(getattr(args, dest)), name)
        for dest, (_, name) in EXPORTS.items()
        if getattr(args, dest, None) is not None
    ]
