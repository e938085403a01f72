"""`gcs-planner vehicles`: run the configured vehicles' links in scale-out mode.

Settings come from `GCS_PLANNER_*` (the broker URL is required, the database and the vehicles
are those the API replicas use); `--vehicle` and `--vehicles-file` add vehicles. Checked
before anything starts, as `serve` checks them: the settings, every vehicle's connection
string and the database (bad input, exit 2), then Redis and the vehicles' ownership (exit 1:
Redis unreachable, or another `gcs-planner vehicles` runs one of the vehicles).
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import TYPE_CHECKING

from gcs_planner.cli.arguments import Subparsers, add_command, choice
from gcs_planner.cli.choices import LOG_LEVELS
from gcs_planner.cli.errors import EXIT_FAILURE, BadInputError
from gcs_planner.cli.service_settings import add_vehicle_options, settings_with_vehicles

if TYPE_CHECKING:
    from gcs_planner.core.config import Settings


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "vehicles",
        "run the vehicle links in scale-out mode (telemetry, uploads, commands, re-plans)",
        "The one owner of the vehicles' links when GCS_PLANNER_BROKER_URL is set: it opens "
        "them, runs their jobs from each vehicle's queue and publishes their state through "
        "Redis; API replicas never open a link.\nExit 1 when Redis is unreachable or another "
        "`gcs-planner vehicles` runs a vehicle, 2 on bad settings.",
    )
    add_vehicle_options(parser, "run")
    parser.add_argument(
        "--log-level", type=choice, choices=LOG_LEVELS, default="info", help="the log level"
    )
    parser.set_defaults(handler=run)


def settings_from_args(args: argparse.Namespace) -> Settings:
    """The environment's settings with the command line's vehicles on top."""
    settings = settings_with_vehicles(args, {})
    if settings.broker_url is None:
        raise BadInputError(
            "GCS_PLANNER_BROKER_URL is not set: `gcs-planner vehicles` runs the vehicle links "
            "of scale-out mode (redis://host:6379/0); without a broker `serve` runs them"
        )
    if not settings.all_vehicles():
        raise BadInputError(
            "no vehicles configured: give --vehicle NAME=URL[,profile], --vehicles-file, "
            "GCS_PLANNER_VEHICLES or GCS_PLANNER_VEHICLES_FILE"
        )
    return settings


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args)
    from gcs_planner.cli.serve import check_database

    database_name = check_database(settings.database)
    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    import redis

    from gcs_planner.distributed.vehicle_process import VehiclesProcess
    from gcs_planner.distributed.vehicle_publisher import OwnedElsewhereError

    process = VehiclesProcess(settings, args.log_level)
    try:
        process.redis.ping()
    except redis.RedisError as exc:
        print(f"gcs-planner: Redis unreachable: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    print(f"gcs-planner: vehicles process on db {database_name}", flush=True)
    try:
        return process.run()
    except OwnedElsewhereError as exc:
        print(f"gcs-planner: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except redis.RedisError as exc:  # lost before the worker started (it reconnects itself)
        print(f"gcs-planner: Redis unreachable: {exc}", file=sys.stderr)
        return EXIT_FAILURE
