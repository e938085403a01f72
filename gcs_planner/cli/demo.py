"""`gcs-planner demo`: the main job on built-in defaults, from scenario to a verified upload.

Plans over the built-in real DEM (USGS Jacksboro, shipped with matplotlib), writes the report,
the plot and the mission files, then starts a mock autopilot on loopback, uploads the mission to
it over real UDP and prints what the vehicle read back.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError
from gcs_planner.cli.plan import ProgressBar, summary
from gcs_planner.exports import build_mission_for, render_exports
from gcs_planner.planning.defaults import demo_scenario
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.plotting import plot_plan
from gcs_planner.report import build_report
from gcs_planner.terrain_io import load_terrain
from mission.items import MissionItem
from mission.link import MissionLinkError, connect
from mission.mock import MockAutopilot
from mission.options import MissionOptions


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="run the main job on built-in defaults",
        description="Plan over the built-in DEM, export the mission and upload it to a mock "
        "autopilot on loopback, verifying it by reading it back.",
    )
    parser.add_argument("--out", type=Path, default=Path("demo-output"), help="output folder")
    parser.add_argument("--seed", type=int, default=1, help="random seed of the planner")
    parser.add_argument(
        "--profile", choices=("ardupilot", "px4"), default="ardupilot", help="mock autopilot"
    )
    parser.set_defaults(handler=run)


def _read_back_table(items: list[MissionItem]) -> str:
    rows = [" seq  cmd  frame  lat_deg        lon_deg        alt_m"]
    rows += [
        f"{item.seq:4d} {item.command:4d} {item.frame:6d}  {item.lat_deg:13.7f}  "
        f"{item.lon_deg:13.7f}  {item.alt_m:8.2f}"
        for item in items
    ]
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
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
    (out / "report.json").write_text(json.dumps(build_report(result, scenario), indent=1) + "\n")
    plot_plan(problem, {result.algorithm: result}, out / "plot.png")
    print(f"wrote      {out / 'report.json'}, {out / 'plot.png'}")
    if not result.feasible:
        print("no feasible path: nothing to export or upload")
        return EXIT_FAILURE

    print("2/3 converting the path into a MAVLink mission")
    options = MissionOptions(autopilot=args.profile, speed_m_s=12.0)
    for name, text in render_exports(scenario, terrain, result, options).items():
        (out / name).write_text(text, encoding="utf-8", newline="\n")
        print(f"wrote      {out / name}")
    items = build_mission_for(scenario, terrain, result, options).items

    print(f"3/3 uploading {len(items)} items to a mock {args.profile} autopilot on loopback")
    state_file = out / "vehicle.waypoints"
    home = (items[0].lat_deg, items[0].lon_deg, items[0].alt_m)  # the mission's own home row
    with MockAutopilot(
        "udpin:127.0.0.1:0", profile=args.profile, home=home, state_path=state_file
    ) as vehicle:
        try:
            with connect(vehicle.connect_url, heartbeat_timeout_s=5.0) as client:
                uploaded = client.upload(items)
        except MissionLinkError as exc:
            print(f"upload failed: {exc}")
            return EXIT_FAILURE
    skipped = ", ".join(str(seq) for seq in uploaded.skipped_seqs) or "none"
    print(
        f"uploaded and verified {uploaded.items_sent} items in {uploaded.duration_s:.3f} s "
        f"(retries {uploaded.retries}; seqs rewritten by the autopilot, not compared: {skipped})"
    )
    print("read back from the vehicle:")
    print(_read_back_table(uploaded.read_back))
    print(f"the vehicle's stored mission: {state_file}")
    return EXIT_OK
