"""`gcs-planner demo`: the main job on built-in defaults."""

from __future__ import annotations

import argparse

from gcs_planner.cli.errors import EXIT_OK

PLANNED_STEPS = (
    "plan a path with IPSO over the built-in real DEM (USGS Jacksboro) with threats",
    "write the report, the plot, the .waypoints and the QGroundControl .plan files",
    "start a mock autopilot on loopback, upload the mission and print the verified read-back",
)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser("demo", help="run the main job on built-in defaults")
    parser.add_argument("--out", default="demo-output", help="folder for the demo's files")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    print("gcs-planner demo: the pipeline is not built yet. When it is, this command will:")
    for number, step in enumerate(PLANNED_STEPS, start=1):
        print(f"  {number}. {step}")
    return EXIT_OK
