"""`gcs-planner schema`: print the scenario file's JSON Schema (from the pydantic models)."""

from __future__ import annotations

import argparse
import json

from gcs_planner.cli.arguments import Subparsers, add_command
from gcs_planner.cli.errors import EXIT_OK


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "schema",
        "print the scenario JSON Schema",
        "Print the JSON Schema of scenario files (also in examples/scenario.schema.json).",
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from gcs_planner.planning.scenario import Scenario

    print(json.dumps(Scenario.model_json_schema(), indent=2))
    return EXIT_OK
