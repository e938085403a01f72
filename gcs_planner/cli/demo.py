"""`gcs-planner demo`: the main job on built-in defaults, from scenario to a verified upload.

Plans over the built-in real DEM (USGS Jacksboro, shipped with matplotlib), writes the report,
the plot, the mission files and the plan's fence and rally files, then starts a mock autopilot
on loopback, uploads the mission (to PX4 without its home row), the fence and the rally points
to it over real UDP (each verified by read-back) and prints the mission the vehicle read back.
Then (unless `--no-fly`) a flying mock takes the mission at a speed-up, is armed and started, and
halfway a threat pops up on the path ahead: the vehicle is re-planned and re-routed in the air
(`demo_flight.py`), and `flight.png` / `flight.csv` show what it flew.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from gcs_planner.cli.arguments import Subparsers, add_command, choice, non_negative_int
from gcs_planner.cli.choices import AUTOPILOTS
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError
from gcs_planner.cli.progress import ProgressBar, UploadBar

if TYPE_CHECKING:
    from mission.items import MissionItem


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "demo",
        "run the main job on built-in defaults",
        "Plan over the built-in DEM (USGS Jacksboro), export the mission and upload it to a mock "
        "autopilot\non loopback, verifying it by reading it back.",
    )
    parser.add_argument("--out", type=Path, default=Path("demo-output"), help="output folder")
    parser.add_argument(
        "--seed", type=non_negative_int, default=1, help="random seed of the planner"
    )
    parser.add_argument(
        "--profile",
        type=choice,
        choices=AUTOPILOTS,
        default="ardupilot",
        help="the mock autopilot's firmware, and the mission's",
    )
    parser.add_argument(
        "--no-fly", action="store_true", help="stop after the upload (no flight, no re-plan)"
    )
    parser.set_defaults(handler=run)


def read_back_table(items: list[MissionItem]) -> str:
    """The items as a table for people: commands and frames by name."""
    from mission.items import command_name, frame_name

    header = ("seq", "command", "frame", "lat_deg", "lon_deg", "alt_m")
    rows = ["{:>4}  {:<20}  {:<24}  {:>12}  {:>12}  {:>8}".format(*header)]
    rows += [
        f"{item.seq:4d}  {command_name(item.command):<20}  {frame_name(item.frame):<24}  "
        f"{item.lat_deg:12.7f}  {item.lon_deg:12.7f}  {item.alt_m:8.2f}"
        for item in items
    ]
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    from gcs_planner.cli.plan import fence_summary, summary
    from gcs_planner.exports import build_plan_exports, render_exports
    from gcs_planner.planning.defaults import demo_scenario
    from gcs_planner.planning.planner import PlanOptions, plan
    from gcs_planner.planning.problem import PlanningProblem
    from gcs_planner.plotting import plot_plan
    from gcs_planner.report import build_report
    from gcs_planner.terrain_io import load_terrain
    from mission.geofence import fence_items, rally_items
    from mission.items import MissionType
    from mission.link import MissionLinkError, connect
    from mission.mock import MockAutopilot
    from mission.options import MissionOptions

    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInputError(f"--out: cannot create {out}: {exc.strerror or exc}") from None
    scenario = demo_scenario()
    terrain = load_terrain(scenario.terrain, None)
    problem = PlanningProblem.from_scenario(scenario, terrain)

    print(f"1/3 planning with IPSO over the built-in DEM ({terrain.rows} x {terrain.cols} cells)")
    result = plan(problem, PlanOptions(seed=args.seed), progress=ProgressBar(sys.stderr))
    print(summary(scenario, result))
    report = build_report(result, scenario, terrain)
    (out / "report.json").write_text(json.dumps(report, indent=1) + "\n")
    plot_plan(problem, {result.algorithm: result}, out / "plot.png")
    print(f"wrote      {out / 'report.json'}, {out / 'plot.png'}")
    if not result.feasible:
        print("no feasible path: nothing to export or upload")
        return EXIT_FAILURE

    print("\n".join(fence_summary(scenario, terrain, result)))
    print("2/3 converting the path into a MAVLink mission, its geofence and rally points")
    options = MissionOptions(autopilot=args.profile, speed_m_s=12.0, end="land")  # no RTL back
    exports = build_plan_exports(scenario, terrain, result, options)
    for name, text in render_exports(scenario, terrain, result, options, exports).items():
        (out / name).write_text(text, encoding="utf-8", newline="\n")
        print(f"wrote      {out / name}")
    items = exports.mission.items
    extra = [
        ("fence", MissionType.FENCE, fence_items(exports.fence.geofence)),
        ("rally", MissionType.RALLY, rally_items(exports.rally.points)),
    ]

    print(f"3/3 uploading {len(items)} items to a mock {args.profile} autopilot on loopback")
    state_file = out / "vehicle.waypoints"
    home = (items[0].lat_deg, items[0].lon_deg, items[0].alt_m)  # the mission's own home row
    with MockAutopilot(
        "udpin:127.0.0.1:0", profile=args.profile, home=home, state_path=state_file
    ) as vehicle:
        try:
            with connect(vehicle.connect_url, heartbeat_timeout_s=5.0) as client:
                uploaded = client.upload(items, progress=UploadBar(sys.stderr), home_row=True)
                parts = [
                    (name, client.upload(part, mission_type=mission_type).items_sent)
                    for name, mission_type, part in extra
                    if part
                ]
        except MissionLinkError as exc:
            print(f"upload failed: {exc}")
            return EXIT_FAILURE
    skipped = ", ".join(str(seq) for seq in uploaded.skipped_seqs) or "none"
    print(
        f"uploaded and verified {uploaded.items_sent} items in {uploaded.duration_s:.3f} s "
        f"(retries {uploaded.retries}; seqs rewritten by the autopilot, not compared: {skipped})"
    )
    if uploaded.home_row_dropped:
        print("the home row was not sent: PX4 has no home item, its mission starts at seq 0")
    for name, count in parts:
        print(f"uploaded and verified the {name}: {count} items")
    print("read back from the vehicle:")
    print(read_back_table(uploaded.read_back))
    print(f"the vehicle's stored mission: {state_file}")
    if args.no_fly:
        return EXIT_OK
    from gcs_planner.cli.demo_flight import DemoMission, fly_demo

    return fly_demo(DemoMission(out, args.profile, scenario, terrain, result, items, extra))
