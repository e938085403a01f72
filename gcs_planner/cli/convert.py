"""`gcs-planner convert IN OUT`: a mission between `.waypoints` and `.plan`, by extension.

`.waypoints` to `.waypoints` (or `.plan` to `.plan`) is a normalising rewrite: tabs, LF line
ends, seq from 0, 8-decimal lat/lon. A `.plan` input keeps its firmware and vehicle type,
speeds, geofence and rally points when written as `.plan` again. With `--autopilot`, what that
autopilot would refuse (e.g. terrain frames on PX4) is reported as a warning. Exit 0 on
success, 2 with the file and line (or JSON field) on a malformed or unreadable file.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from gcs_planner.cli.errors import EXIT_OK, BadInputError
from mission.formats.errors import MissionFormatError
from mission.formats.files import mission_format, read_mission_text
from mission.formats.qgc_plan import PlanFile, dump_plan, read_plan
from mission.formats.waypoints import read_waypoints, write_waypoints
from mission.profiles import PROFILES, MissionRuleError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "convert",
        help="convert a mission file between .waypoints and .plan (by extension)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("input", metavar="IN", type=Path, help="a .waypoints or .plan file")
    parser.add_argument("output", metavar="OUT", type=Path, help="a .waypoints or .plan file")
    parser.add_argument(
        "--autopilot",
        choices=sorted(PROFILES),
        default=None,
        help="firmwareType of a .plan output (default: the input .plan's, else ardupilot)",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    source: Path = args.input
    target: Path = args.output
    try:
        in_format, out_format = mission_format(source), mission_format(target)
    except MissionFormatError as exc:
        raise BadInputError(str(exc)) from None
    try:
        text = read_mission_text(source)
    except OSError as exc:
        raise BadInputError(f"{source}: cannot read: {exc.strerror or exc}") from None
    try:
        plan = read_plan(text) if in_format == "plan" else PlanFile(items=read_waypoints(text))
    except MissionFormatError as exc:
        raise BadInputError(f"{source}: {exc}") from None
    if args.autopilot is not None:
        profile = PROFILES[args.autopilot]
        plan = replace(plan, firmware_type=profile.firmware_type)
        try:
            profile.check_items(plan.items)
        except MissionRuleError as exc:  # converted anyway: the file is still a valid mission
            print(f"gcs-planner: warning: {exc}", file=sys.stderr)
    if out_format == "plan":
        if not plan.items:
            raise BadInputError(f"{source}: no items: a .plan needs at least the home item")
        output = dump_plan(plan)
    else:
        output = write_waypoints(plan.items)
    try:
        target.write_text(output, encoding="utf-8", newline="\n")
    except OSError as exc:
        raise BadInputError(f"{target}: cannot write: {exc.strerror or exc}") from None
    print(f"wrote {target} ({len(plan.items)} items, {out_format})")
    return EXIT_OK
