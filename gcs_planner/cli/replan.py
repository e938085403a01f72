"""`replan`: re-plan one flying vehicle around pop-up threats.

Reads the mission the vehicle flies (downloaded and mapped into the scenario's local frame),
checks its remaining legs against the new threats, plans a new path from where the vehicle
will be when the new mission takes over, and with `--upload` replaces the mission safely
(`mission.link.replace`). Exit 0 rerouted or not needed, 1 infeasible or failed, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from gcs_planner.cli.arguments import Subparsers, add_command, choice, positive_float
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError

if TYPE_CHECKING:
    from gcs_planner.replan.conflict import Cylinder

POLICIES = ("hold", "rtl", "continue")


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "replan",
        "re-plan a flying vehicle around pop-up threats",
        "Re-plan the mission a vehicle flies around new threats: download its mission, check\n"
        "the legs still to fly, plan from where it will be, and with --upload replace the\n"
        "mission in flight. Exit 0 rerouted or not needed, 1 infeasible or failed, 2 bad input.",
    )
    parser.add_argument("scenario", metavar="SCENARIO", type=Path, help="the scenario JSON")
    parser.add_argument("--connect", required=True, metavar="URL", help="udpout:HOST:PORT, ...")
    parser.add_argument(
        "--add-threat", action="append", default=[], metavar="X,Y,R[,TOP]",
        help="a new threat: local x_m, y_m, radius_m and optional top_m AMSL (repeatable)",
    )  # fmt: skip
    parser.add_argument(
        "--remove-threat", action="append", default=[], type=int, metavar="INDEX",
        help="drop the scenario's threat INDEX (repeatable)",
    )  # fmt: skip
    parser.add_argument("--upload", action="store_true", help="replace the vehicle's mission")
    parser.add_argument("--report", type=Path, metavar="FILE", help="write the result as JSON")
    parser.add_argument(
        "--on-infeasible", type=choice, choices=POLICIES, default="hold",
        help="what the vehicle does when no safe path exists (with --upload)",
    )  # fmt: skip
    parser.add_argument(
        "--time-scale", type=positive_float, default=1.0,
        help="vehicle seconds per wall second (a mock autopilot's --speedup)",
    )  # fmt: skip
    parser.add_argument("--replan-of", default=None, help="id of the plan being replaced")
    parser.add_argument("--target-system", type=int, default=1, help="vehicle system id")
    parser.add_argument(
        "--heartbeat-timeout-s", type=positive_float, default=5.0, help="wait for first contact"
    )
    parser.set_defaults(handler=run)


def parse_threat(text: str) -> Cylinder:
    """X,Y,R[,TOP] in metres; BadInputError naming the part that is wrong."""
    from gcs_planner.replan.conflict import Cylinder

    parts = [part.strip() for part in text.split(",")]
    if len(parts) not in (3, 4):
        raise BadInputError(f"--add-threat: {text!r} is not X,Y,R[,TOP]")
    values = []
    for name, part in zip(("x_m", "y_m", "radius_m", "top_m"), parts, strict=False):
        try:
            value = float(part)
        except ValueError:
            raise BadInputError(f"--add-threat {name}: {part!r} is not a number") from None
        if not math.isfinite(value):
            raise BadInputError(f"--add-threat {name}: must be a finite number, got {part}")
        values.append(value)
    if not values[2] > 0:
        raise BadInputError(f"--add-threat radius_m: must be positive, got {parts[2]}")
    return Cylinder(values[0], values[1], values[2], values[3] if len(values) == 4 else None)


def run(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from gcs_planner.planning.errors import ScenarioError
    from gcs_planner.planning.scenario import Threat
    from gcs_planner.replan.planning import changed_scenario
    from gcs_planner.replan.policy import InfeasiblePolicy
    from gcs_planner.replan.replan import FAILED, INFEASIBLE, ReplanRequest, replan_vehicle
    from gcs_planner.terrain_io import load_scenario_file
    from mission.link.errors import MissionLinkError
    from mission.link.urls import parse_url

    added = [parse_threat(text) for text in args.add_threat]
    if not added:
        raise BadInputError("--add-threat: give at least one new threat")
    for cylinder in added:
        try:
            Threat(x_m=cylinder.x_m, y_m=cylinder.y_m, radius_m=cylinder.radius_m,
                   top_m=cylinder.top_m)  # fmt: skip
        except ValidationError as exc:
            error = exc.errors()[0]
            field = ".".join(str(part) for part in error["loc"])
            raise BadInputError(f"--add-threat {field}: {error['msg']}") from None
    try:
        parse_url(args.connect)
    except ValueError as exc:
        raise BadInputError(f"--connect: {exc}") from None
    if not 0 <= args.target_system <= 255:
        raise BadInputError(f"--target-system: must be 0..255, got {args.target_system}")
    try:
        scenario, terrain = load_scenario_file(args.scenario)
        changed_scenario(scenario, added, args.remove_threat)
    except ScenarioError as error:
        raise BadInputError(f"{args.scenario}: {error}") from None
    request = ReplanRequest(
        added=added, removed=args.remove_threat, upload=args.upload,
        policy=InfeasiblePolicy(args.on_infeasible), replan_of=args.replan_of,
        time_scale=args.time_scale,
    )  # fmt: skip
    from mission.link.vehicle_link import open_vehicle_link

    try:
        with open_vehicle_link(args.connect, target_system=args.target_system,
                               heartbeat_timeout_s=args.heartbeat_timeout_s) as link:  # fmt: skip
            result = replan_vehicle(link, scenario, terrain, request)
    except (MissionLinkError, OSError, ValueError) as exc:
        print(f"gcs-planner: replan failed: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    report = result.to_dict()
    print(f"outcome    {result.outcome}: {result.reason}")
    if result.procedure:
        print(f"procedure  {' -> '.join(result.procedure)}")
    if args.report is not None:
        try:
            args.report.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        except OSError as exc:
            print(f"gcs-planner: cannot write {args.report}: {exc.strerror}", file=sys.stderr)
            return EXIT_FAILURE
        print(f"report     {args.report}")
    return EXIT_FAILURE if result.outcome in (INFEASIBLE, FAILED) else EXIT_OK
