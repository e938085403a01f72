"""The service's database through SQLAlchemy 2 Core: a SQLite file (WAL) or PostgreSQL by URL.

`Database(target)` takes a SQLite file path or a database URL (`sqlite:///...`,
`postgresql+psycopg://...`; a bare `postgresql://` uses psycopg 3). Each unit of work is one
transaction (`connect()`): it commits when the block ends without an error, rolls back otherwise.
SQLite gets a fresh connection per unit of work (no pool), so every thread has its own; WAL lets
readers proceed while a writer commits. PostgreSQL uses a small connection pool.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import URL, Connection, Engine, make_url
from sqlalchemy.exc import ArgumentError, SQLAlchemyError
from sqlalchemy.pool import NullPool

BUSY_TIMEOUT_S = 10.0
POOL_SIZE = 5
CONNECT_TIMEOUT_S = 5  # PostgreSQL (libpq's default: wait forever)
SUPPORTED_BACKENDS = ("sqlite", "postgresql")


class DatabaseURLError(ValueError):
    """A database URL that names no usable database (the message is safe to show)."""


def utc_now_iso() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def database_url(target: Path | str) -> URL:
    """The SQLAlchemy URL of a SQLite file path or of a database URL string."""
    if isinstance(target, Path) or "://" not in target:
        return URL.create("sqlite+pysqlite", database=str(Path(target)))
    try:
        url = make_url(target)
    except ArgumentError:
        raise DatabaseURLError("not a database URL (e.g. postgresql+psycopg://host/db)") from None
    if url.get_backend_name() not in SUPPORTED_BACKENDS:
        backend = url.get_backend_name()
        raise DatabaseURLError(f"unsupported database {backend!r}: use sqlite or postgresql")
    if url.get_backend_name() == "postgresql" and url.drivername != "postgresql+psycopg":
        url = url.set(drivername="postgresql+psycopg")  # psycopg 3 is the one driver shipped
    return url


def describe_error(exc: SQLAlchemyError) -> str:
    """The driver's own first line ("unable to open database file", "connection refused"),
    without SQLAlchemy's SQL echo and parameters."""
    original = getattr(exc, "orig", None)
    text = str(original if original is not None else exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.close()


class Database:
    """The service's database. `create_schema()` once (migrates to the newest schema), then
    `connect()` per unit of work. `target` (a str) is what worker processes are handed."""

    def __init__(self, target: Path | str) -> None:
        self.url = database_url(target)
        self.target = self.url.render_as_string(hide_password=False)
        self.is_sqlite = self.url.get_backend_name() == "sqlite"
        self.path: Path | None = Path(self.url.database or "") if self.is_sqlite else None
        self._engine: Engine | None = None

    def __repr__(self) -> str:
        return f"Database({self.name!r})"

    @property
    def name(self) -> str:
        """The SQLite file, or the URL without its password: safe to print and log."""
        if self.path is not None:
            return str(self.path)
        return self.url.render_as_string(hide_password=True)

    @property
    def engine(self) -> Engine:
        """Created on first use, so a `Database` costs nothing until it is queried."""
        if self._engine is None:
            self._engine = self._create_engine()
        return self._engine

    def _create_engine(self) -> Engine:
        if self.is_sqlite:
            engine = sa.create_engine(
                self.url, poolclass=NullPool, connect_args={"timeout": BUSY_TIMEOUT_S}
            )
            sa.event.listen(engine, "connect", _sqlite_pragmas)
            return engine
        return sa.create_engine(
            self.url,
            pool_size=POOL_SIZE,
            max_overflow=2 * POOL_SIZE,
            pool_pre_ping=True,
            connect_args={"connect_timeout": CONNECT_TIMEOUT_S},  # a server away never hangs
        )

    def create_schema(self) -> None:
        """Create the SQLite folder, switch the file to WAL (a persistent setting) and upgrade
        the schema to the newest migration."""
        from gcs_planner.storage.migrate import upgrade

        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.engine.connect() as conn:
                conn.exec_driver_sql("PRAGMA journal_mode=WAL")
        upgrade(self)

    @contextmanager
    def connect(self) -> Iterator[Connection]:
        """One transaction: commits when the block ends without an error, rolls back otherwise."""
        with self.engine.begin() as conn:
            yield conn

    def fetch_blob(self, statement: sa.Select[bytes]) -> bytes | None:
        """The one binary value `statement` selects, or None. On PostgreSQL the result comes in
        psycopg's binary format: a 32 MB terrain then reads about 3 times faster than as text."""
        if self.is_sqlite:
            with self.connect() as conn:
                value = conn.execute(statement).scalar_one_or_none()
            return None if value is None else bytes(value)
        compiled = statement.compile(dialect=self.engine.dialect)
        with self.engine.connect() as conn:
            driver = conn.connection.driver_connection
            with driver.cursor(binary=True) as cursor:  # type: ignore[union-attr]
                row = cursor.execute(str(compiled), compiled.params).fetchone()
            conn.rollback()
        return None if row is None or row[0] is None else bytes(row[0])

    def journal_mode(self) -> str:
        with self.engine.connect() as conn:
            return str(conn.exec_driver_sql("PRAGMA journal_mode").scalar_one())

    def ping(self) -> bool:
        """True when the database answers a query on the plans table (readiness)."""
        from gcs_planner.storage.schema import plans

        try:
            with self.connect() as conn:
                conn.execute(sa.select(sa.func.count()).select_from(plans)).scalar_one()
        except SQLAlchemyError:
            return False
        return True

    def dispose(self) -> None:
        """Close the pooled connections (PostgreSQL); the next query opens new ones."""
        if self._engine is not None:
            self._engine.dispose()
