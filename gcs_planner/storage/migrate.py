"""Schema migrations (Alembic): upgrade a database to the newest schema, report its revision.

A database written by the first release (raw `sqlite3`, no `alembic_version` table) has exactly
the baseline revision's tables: it is stamped at the baseline and then upgraded in place, so its
plans, terrains and uploads stay. On PostgreSQL an advisory lock lets one process upgrade at a time.
"""

from __future__ import annotations

from importlib.resources import files

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy.engine import Connection

from gcs_planner.storage.db import Database

BASELINE_REVISION = "0001"
UPGRADE_LOCK_KEY = 0x6763_7370  # "gcsp": the advisory lock every upgrading process takes


def alembic_config(connection: Connection | None = None) -> Config:
    """The migrations' configuration, from the package (no alembic.ini needed)."""
    config = Config()
    config.set_main_option("script_location", str(files("gcs_planner.storage") / "migrations"))
    config.attributes["connection"] = connection
    return config


def head_revision() -> str:
    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    if head is None:
        raise RuntimeError("the package has no migrations")
    return head


def upgrade(db: Database, revision: str = "head") -> None:
    """Upgrade the schema in one transaction (PostgreSQL: serialised across processes)."""
    with db.engine.begin() as conn:
        if not db.is_sqlite:
            conn.execute(sa.text("SELECT pg_advisory_xact_lock(:key)"), {"key": UPGRADE_LOCK_KEY})
        config = alembic_config(conn)
        tables = set(sa.inspect(conn).get_table_names())
        if "plans" in tables and "alembic_version" not in tables:
            command.stamp(config, BASELINE_REVISION)  # the first release: baseline tables only
        command.upgrade(config, revision)


def current_revision(db: Database) -> str | None:
    """The database's schema revision; None for an empty database or one never migrated (a
    SQLite file that does not exist is not created)."""
    if db.path is not None and not db.path.exists():
        return None
    with db.engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()
