"""`gcs-planner convert IN OUT`: a mission between `.waypoints` and `.plan`, by extension.

`.waypoints` to `.waypoints` (or `.plan` to `.plan`) is a normalising rewrite: tabs, LF line
ends, seq from 0, 8-decimal lat/lon. A `.plan` input keeps its firmware and vehicle type,
speeds, geofence and rally points when written as `.plan` again. A `.plan`'s geofence and rally
points go to `--fence FILE.waypoints` / `--rally FILE.waypoints` when it is written as
`.waypoints` (else they are dropped, with a warning); for `.waypoints` to `.plan` those options
name the fence and rally files to put into the `.plan`. With `--autopilot`, what that autopilot
would refuse (e.g. terrain frames on PX4) is reported as a warning. Exit 0 on success, 2 with
the file and line (or JSON field) on a malformed or unreadable file.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from gcs_planner.cli.arguments import Subparsers, add_command, choice
from gcs_planner.cli.choices import AUTOPILOTS
from gcs_planner.cli.errors import EXIT_OK, BadInputError
from gcs_planner.cli.outputs import OutputSpec, check_outputs

if TYPE_CHECKING:
    from mission.formats.qgc_plan import PlanFile
    from mission.items import MissionItem

FENCE = OutputSpec("--fence", (".waypoints", ".txt"))
RALLY = OutputSpec("--rally", (".waypoints", ".txt"))


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "convert",
        "convert a mission file between .waypoints and .plan (by extension)",
        __doc__ or "",
    )
    parser.add_argument("input", metavar="IN", type=Path, help="a .waypoints or .plan file")
    parser.add_argument("output", metavar="OUT", type=Path, help="a .waypoints or .plan file")
    parser.add_argument(
        "--autopilot",
        type=choice,
        choices=AUTOPILOTS,
        default=None,
        help="firmwareType of a .plan output, and whose rules to warn about "
        "(default: the input .plan's, else ardupilot)",
    )
    parser.add_argument(
        "--fence",
        type=Path,
        metavar="FILE.waypoints",
        help=".plan -> .waypoints: write the geofence items here; .waypoints -> .plan: read "
        "the geofence from here",
    )
    parser.add_argument(
        "--rally",
        type=Path,
        metavar="FILE.waypoints",
        help=".plan -> .waypoints: write the rally items here; .waypoints -> .plan: read "
        "the rally points from here",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from mission.formats.errors import MissionFormatError
    from mission.formats.files import mission_format, read_mission_text
    from mission.formats.qgc_plan import PlanFile, dump_plan, read_plan
    from mission.formats.waypoints import read_waypoints, write_waypoints
    from mission.profiles import PROFILES, MissionRuleError

    source: Path = args.input
    target: Path = args.output
    try:
        in_format, out_format = mission_format(source), mission_format(target)
    except MissionFormatError as exc:
        raise BadInputError(str(exc)) from None
    _check_side_files(args, in_format, out_format)
    try:
        text = read_mission_text(source)
    except OSError as exc:
        raise BadInputError(f"{source}: cannot read: {exc.strerror or exc}") from None
    try:
        plan = read_plan(text) if in_format == "plan" else PlanFile(items=read_waypoints(text))
    except MissionFormatError as exc:
        raise BadInputError(f"{source}: {exc}") from None
    if out_format == "plan" and in_format == "waypoints":
        plan = _with_side_files(plan, args.fence, args.rally)
    if args.autopilot is not None:
        profile = PROFILES[args.autopilot]
        plan = replace(plan, firmware_type=profile.firmware_type)
        try:
            profile.check_items(plan.items)
        except MissionRuleError as exc:  # converted anyway: the file is still a valid mission
            print(f"gcs-planner: warning: {exc}", file=sys.stderr)
    side_texts: dict[Path, str] = {}
    if out_format == "plan":
        if not plan.items:
            raise BadInputError(f"{source}: no items: a .plan needs at least the home item")
        output = dump_plan(plan)
    else:
        output = write_waypoints(plan.items)
        if in_format == "plan":
            side_texts = _side_texts(plan, args.fence, args.rally)
    for path, content in [(target, output), *side_texts.items()]:
        try:
            path.write_text(content, encoding="utf-8", newline="\n")
        except OSError as exc:
            raise BadInputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    print(f"wrote {target} ({len(plan.items)} items, {out_format})")
    for path, content in side_texts.items():
        print(f"wrote {path} ({len(content.splitlines()) - 1} items, waypoints)")
    return EXIT_OK


def _check_side_files(args: argparse.Namespace, in_format: str, out_format: str) -> None:
    """--fence/--rally only for .plan <-> .waypoints; outputs checked before anything is read."""
    given = [(spec, path) for spec, path in ((FENCE, args.fence), (RALLY, args.rally)) if path]
    if not given:
        return
    if in_format == out_format:
        raise BadInputError(
            f"{given[0][0].option}: only for .plan <-> .waypoints (a {in_format} to {out_format} "
            "conversion keeps or has no fence and rally)"
        )
    if in_format == "plan":
        check_outputs(dict(given), inputs=[("IN", args.input), ("OUT", args.output)])


def _with_side_files(plan: PlanFile, fence: Path | None, rally: Path | None) -> PlanFile:
    """The .plan with the fence and rally files' contents, saying what it cannot carry."""
    from mission.formats.qgc_fence import geofence_json, rally_json
    from mission.geofence import RETURN_POINT, fence_from_items, rally_from_items

    if fence is not None:
        items = _load_side_file(fence, "--fence")
        if any(item.command == RETURN_POINT for item in items):
            print(
                f"gcs-planner: warning: {fence}: the fence return point (5000) was dropped: "
                "a .plan's geoFence has no place for it",
                file=sys.stderr,
            )
        plan = replace(plan, geofence=geofence_json(fence_from_items(items)))
    if rally is not None:
        points = rally_from_items(_load_side_file(rally, "--rally"))
        plan = replace(plan, rally_points=rally_json(points))
    return plan


def _load_side_file(path: Path, option: str) -> list[MissionItem]:
    """The checked items of a fence (--fence) or rally (--rally) file; BadInputError."""
    from mission.formats.errors import MissionFormatError
    from mission.formats.fence_files import load_fence_file, load_rally_file

    loader = load_fence_file if option == "--fence" else load_rally_file
    try:
        return loader(path)
    except FileNotFoundError:
        raise BadInputError(f"{option}: {path} does not exist") from None
    except OSError as exc:
        raise BadInputError(f"{option}: cannot read {path}: {exc.strerror or exc}") from None
    except MissionFormatError as exc:
        raise BadInputError(f"{option}: {path}: {exc}") from None


def _side_texts(plan: PlanFile, fence: Path | None, rally: Path | None) -> dict[Path, str]:
    """The fence and rally files asked for; a warning for each non-empty part not asked for."""
    from mission.formats.waypoints import write_waypoints
    from mission.geofence import fence_items, rally_items

    geofence, points = plan.fence(), plan.rally()
    parts = (
        (fence, "--fence", "geofence", len(geofence.polygons) + len(geofence.circles), "areas"),
        (rally, "--rally", "rally points", len(points), "points"),
    )
    for path, option, what, count, unit in parts:
        if path is None and count:
            print(
                f"gcs-planner: warning: the .plan's {what} ({count} {unit}) were dropped: a "
                f".waypoints file holds only the mission (use {option} FILE.waypoints)",
                file=sys.stderr,
            )
    texts: dict[Path, str] = {}
    if fence is not None:
        if plan.geofence.get("breachReturn") is not None:
            print(
                "gcs-planner: warning: the .plan's geoFence breachReturn was dropped: the fence "
                "items written hold only polygons and circles",
                file=sys.stderr,
            )
        texts[fence] = write_waypoints(fence_items(geofence))
    if rally is not None:
        texts[rally] = write_waypoints(rally_items(points))
    return texts
