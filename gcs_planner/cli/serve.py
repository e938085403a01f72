"""`gcs-planner serve`: run the planning service (FastAPI on uvicorn) with its worker pool.

Settings come from `GCS_PLANNER_*` environment variables; the options here override them.
The API token is read from the environment only (`GCS_PLANNER_API_TOKEN`), never from argv.
Everything that can fail is checked before the service claims to serve: the settings, every
configured vehicle's connection string, the database, and the address (the listening socket is
bound here and handed to uvicorn). A port already taken exits 1; bad input exits 2.
"""

from __future__ import annotations

import argparse
import errno
import socket
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs_planner.cli.arguments import Subparsers, add_command, choice
from gcs_planner.cli.choices import LOG_LEVELS
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError
from gcs_planner.cli.service_settings import add_vehicle_options, settings_with_vehicles

if TYPE_CHECKING:
    from gcs_planner.core.config import Settings

GRACEFUL_SHUTDOWN_S = 5


class PortTakenError(Exception):
    """Another program listens on the address `serve` was asked to use."""


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "serve",
        "run the planning service (REST API, worker pool, SQLite)",
        "Serve the planner over HTTP. Environment: GCS_PLANNER_* (docs/service.md); the options "
        "override it.\nExit 1 when the port is taken, 2 on bad settings.",
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to bind")
    parser.add_argument("--port", type=int, default=8000, help="TCP port")
    parser.add_argument(
        "--db", type=Path, help="SQLite database file (default: DATA_DIR/gcs-planner.sqlite)"
    )
    parser.add_argument(
        "--data-dir", type=Path, help="folder of the default database (default: ./data)"
    )
    parser.add_argument("--workers", type=int, help="plan worker processes (default: 1)")
    add_vehicle_options(parser, "upload to")
    parser.add_argument(
        "--log-level", type=choice, choices=LOG_LEVELS, default="info", help="uvicorn's log level"
    )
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
    return settings_with_vehicles(args, overrides)


def check_database(target: Path | str) -> str:
    """Open (or create) and upgrade the database now, so a bad path or URL is a message, not a
    startup traceback. Returns the database's name safe to print (no password)."""
    from sqlalchemy.exc import SQLAlchemyError

    from gcs_planner.storage.db import Database, DatabaseURLError, describe_error

    try:
        database = Database(target)
    except DatabaseURLError as exc:
        raise BadInputError(f"database URL: {exc}") from None
    try:
        database.create_schema()
    except OSError as exc:
        raise BadInputError(f"database {database.name}: {exc}") from None
    except SQLAlchemyError as exc:
        raise BadInputError(f"database {database.name}: {describe_error(exc)}") from None
    finally:
        database.dispose()
    return database.name


def bind_listener(host: str, port: int) -> socket.socket:
    """The service's listening socket, bound now. PortTakenError when another program has the
    port; BadInputError when the address cannot be used at all."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise BadInputError(f"--host {host}: {exc.strerror}") from None
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn: TIME_WAIT is free
    try:
        sock.bind(address)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise PortTakenError(f"port {port} on {host} is taken by another program") from None
        raise BadInputError(f"--host {host} --port {port}: cannot bind: {exc.strerror}") from None
    return sock


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args)
    database_name = check_database(settings.database)
    if settings.tokens_file is not None:
        from gcs_planner.api.roles import read_tokens_file

        try:
            read_tokens_file(settings.tokens_file)
        except ValueError as exc:
            raise BadInputError(str(exc)) from None
    try:
        listener = bind_listener(args.host, args.port)
    except PortTakenError as exc:
        print(f"gcs-planner: {exc}; pick another with --port", file=sys.stderr)
        return EXIT_FAILURE
    with listener:
        import uvicorn

        from gcs_planner.api.main import create_app

        config = uvicorn.Config(
            create_app(settings),
            host=args.host,
            port=args.port,
            log_level=args.log_level,
            timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S,  # open event streams must not block
        )
        server = uvicorn.Server(config)
        where = f"http://{args.host}:{args.port}"
        print(f"gcs-planner: serving on {where} (db {database_name})", flush=True)
        server.run(sockets=[listener])
    if not server.started:
        print("gcs-planner: the service did not start (see the log above)", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK
