"""`gcs-planner schema`: print the scenario file's JSON Schema (from the pydantic models)."""

from __future__ import annotations

import argparse
import json

from gcs_planner.cli.errors import EXIT_OK
from gcs_planner.planning.scenario import Scenario


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser("schema", help="print the scenario JSON Schema")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    print(json.dumps(Scenario.model_json_schema(), indent=2))
    return EXIT_OK
