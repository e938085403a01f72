"""`gcs-planner db upgrade` / `db current`: migrate the service's database, show its revision.

The database is `--database-url`, else `--db` (a SQLite file), else the service's settings
(`GCS_PLANNER_DATABASE_URL`, `GCS_PLANNER_DB_PATH`, `GCS_PLANNER_DATA_DIR`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import cast

from gcs_planner.cli.arguments import CliParser, Subparsers, add_command
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "db",
        "migrate the service's database (upgrade, current)",
        "Upgrade the service's database to the newest schema, or show its schema revision.",
    )
    actions = cast(
        Subparsers,
        parser.add_subparsers(title="actions", metavar="ACTION", parser_class=CliParser),
    )
    actions.required = True
    for name, summary, handler in (
        ("upgrade", "upgrade the schema to the newest revision (keeps the data)", run_upgrade),
        ("current", "print the schema revision and whether it is the newest", run_current),
    ):
        action = add_command(actions, name, summary, summary[0].upper() + summary[1:] + ".")
        action.add_argument("--database-url", help="e.g. postgresql+psycopg://user@host/db")
        action.add_argument("--db", type=Path, help="SQLite database file")
        action.set_defaults(handler=handler)


def _target(args: argparse.Namespace) -> str:
    if args.database_url:
        return str(args.database_url)
    if args.db is not None:
        return str(args.db)
    from pydantic import ValidationError

    from gcs_planner.core.config import Settings

    try:
        return Settings().database
    except ValidationError as exc:
        first = exc.errors()[0]
        raise BadInputError(
            f"settings: {'.'.join(map(str, first['loc']))}: {first['msg']}"
        ) from None


def _run(args: argparse.Namespace, upgrade: bool) -> int:
    from sqlalchemy.exc import SQLAlchemyError

    from gcs_planner.storage import migrate
    from gcs_planner.storage.db import Database, DatabaseURLError, describe_error

    try:
        database = Database(_target(args))
    except DatabaseURLError as exc:
        raise BadInputError(f"--database-url: {exc}") from None
    head = migrate.head_revision()
    try:
        if upgrade:
            database.create_schema()
        revision = migrate.current_revision(database)
    except (OSError, SQLAlchemyError) as exc:
        reason = describe_error(exc) if isinstance(exc, SQLAlchemyError) else str(exc)
        print(f"gcs-planner: database {database.name}: {reason}", file=sys.stderr)
        return EXIT_FAILURE
    finally:
        database.dispose()
    state = "the newest" if revision == head else f"the newest is {head}"
    print(f"{database.name}: revision {revision or 'none (not migrated)'} ({state})")
    return EXIT_OK


def run_upgrade(args: argparse.Namespace) -> int:
    return _run(args, upgrade=True)


def run_current(args: argparse.Namespace) -> int:
    return _run(args, upgrade=False)
