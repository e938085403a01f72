"""`gcs-planner serve`: run the planning service (FastAPI on uvicorn) with its worker pool.

Settings come from `GCS_PLANNER_*` environment variables; the options here override them.
The API token is read from the environment only (`GCS_PLANNER_API_TOKEN`), never from argv.
"""

from __future__ import annotations

import argparse
import sqlite3
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from gcs_planner.cli.errors import EXIT_OK, BadInputError
from gcs_planner.core.config import Settings, VehicleConfig, parse_vehicle_option
from gcs_planner.storage.db import Database

LOG_LEVELS = ("critical", "error", "warning", "info", "debug")
GRACEFUL_SHUTDOWN_S = 5


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "serve",
        help="run the planning service (REST API, worker pool, SQLite)",
        description="Serve the planner over HTTP. Environment: GCS_PLANNER_* (docs/service.md).",
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    parser.add_argument("--db", type=Path, help="SQLite database file")
    parser.add_argument("--data-dir", type=Path, help="folder for the default database")
    parser.add_argument("--workers", type=int, help="plan worker processes")
    parser.add_argument(
        "--vehicle",
        action="append",
        default=[],
        metavar="NAME=URL[,profile]",
        help="a vehicle to upload to (repeatable), e.g. copter=udpout:127.0.0.1:14550,ardupilot",
    )
    parser.add_argument("--vehicles-file", type=Path, help="TOML or JSON file with [[vehicles]]")
    parser.add_argument("--log-level", choices=LOG_LEVELS, default="info")
    parser.set_defaults(handler=run)


def settings_from_args(args: argparse.Namespace) -> Settings:
    """The environment's settings with the command line's options on top."""
    if not 0 < args.port < 65536:
        raise BadInputError(f"--port {args.port}: must be 1..65535")
    overrides: dict[str, Any] = {}
    for option, name in (("db", "db_path"), ("data_dir", "data_dir"), ("workers", "workers")):
        value = getattr(args, option)
        if value is not None:
            overrides[name] = value
    if args.vehicles_file is not None:
        overrides["vehicles_file"] = args.vehicles_file
    try:
        vehicles: list[VehicleConfig] = [parse_vehicle_option(text) for text in args.vehicle]
        settings = Settings(**overrides)
        if vehicles:
            settings = settings.model_copy(update={"vehicles": [*settings.vehicles, *vehicles]})
        settings.all_vehicles()
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(part) for part in first["loc"])
        raise BadInputError(f"setting {field}: {first['msg']}") from None
    except ValueError as exc:
        raise BadInputError(str(exc)) from None
    return settings


def check_database(path: Path) -> None:
    """Open (or create) the database now, so a bad path is a message, not a startup traceback."""
    try:
        Database(path).create_schema()
    except (OSError, sqlite3.Error) as exc:
        raise BadInputError(f"database {path}: {exc}") from None


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from gcs_planner.api.main import create_app

    settings = settings_from_args(args)
    check_database(settings.database_path)
    app = create_app(settings)
    print(f"gcs-planner: serving on http://{args.host}:{args.port} (db {settings.database_path})")
    uvicorn.run(
        app,
        host=args.host,
        port=args.port,
        log_level=args.log_level,
        timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S,  # open event streams must not block a stop
    )
    return EXIT_OK
