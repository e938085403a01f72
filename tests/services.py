"""The real services the tests use: PostgreSQL (a database per test or per API test app).

`GCS_PLANNER_TEST_POSTGRES_URL` names the server (default: the machine's 127.0.0.1:5432, trust
auth, database `test`). A test that needs it skips with the reason when it is unreachable, unless
`GCS_PLANNER_REQUIRE_SERVICES=1` (CI), under which it fails: CI never passes by skipping.

Databases are created from `template0` with the session's unique prefix, which the environment
carries (`PREFIX_ENV`) so helpers called outside fixtures (`make_settings`) find them; the session
fixture drops every database of its prefix at the end.
"""

from __future__ import annotations

import hashlib
import os
import uuid
from pathlib import Path

import psycopg
from psycopg import sql
from sqlalchemy.engine import make_url

POSTGRES_URL_ENV = "GCS_PLANNER_TEST_POSTGRES_URL"
REQUIRE_ENV = "GCS_PLANNER_REQUIRE_SERVICES"
PREFIX_ENV = "GCS_PLANNER_TEST_PG_PREFIX"
BACKEND_ENV = "GCS_PLANNER_TEST_BACKEND"  # "postgresql" while an API module runs on PostgreSQL
DEFAULT_POSTGRES_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
CONNECT_TIMEOUT_S = 3
BACKENDS = ("sqlite", "postgresql")


def services_required() -> bool:
    return os.environ.get(REQUIRE_ENV, "") not in ("", "0")


def admin_url() -> str:
    return os.environ.get(POSTGRES_URL_ENV, DEFAULT_POSTGRES_URL)


def _connect(url: str) -> psycopg.Connection[tuple[object, ...]]:
    parsed = make_url(url)
    return psycopg.connect(
        host=parsed.host or "127.0.0.1",
        port=parsed.port or 5432,
        user=parsed.username or "postgres",
        password=parsed.password,
        dbname=parsed.database or "postgres",
        connect_timeout=CONNECT_TIMEOUT_S,
        autocommit=True,  # CREATE/DROP DATABASE cannot run in a transaction
    )


def unreachable_reason() -> str | None:
    """None when the PostgreSQL server answers; else why not (for the skip or failure)."""
    try:
        with _connect(admin_url()) as conn:
            conn.execute("SELECT 1")
    except psycopg.Error as exc:
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return f"PostgreSQL at {make_url(admin_url()).render_as_string()} unreachable: {first_line}"
    return None


def new_prefix() -> str:
    return f"gcsp_test_{os.getpid()}_{uuid.uuid4().hex[:8]}_"


def database_url(name: str) -> str:
    return (
        make_url(admin_url())
        .set(drivername="postgresql+psycopg", database=name)
        .render_as_string(hide_password=False)
    )


def create_database(prefix: str, key: str | None = None) -> str:
    """A new empty database (or the existing one of `key`) under `prefix`; returns its URL."""
    suffix = hashlib.sha1(key.encode()).hexdigest()[:16] if key else uuid.uuid4().hex[:16]
    name = prefix + suffix
    with _connect(admin_url()) as conn:
        exists = conn.execute("SELECT 1 FROM pg_database WHERE datname = %s", (name,)).fetchone()
        if exists is None:
            conn.execute(
                sql.SQL("CREATE DATABASE {} TEMPLATE template0").format(sql.Identifier(name))
            )
    return database_url(name)


def drop_databases(prefix: str) -> list[str]:
    """Drop every database whose name starts with `prefix` (closing its connections)."""
    with _connect(admin_url()) as conn:
        names = [
            str(row[0])
            for row in conn.execute(
                "SELECT datname FROM pg_database WHERE starts_with(datname, %s)", (prefix,)
            ).fetchall()
        ]
        for name in names:
            conn.execute(sql.SQL("DROP DATABASE {} WITH (FORCE)").format(sql.Identifier(name)))
    return names


def api_database_url(data_dir: Path) -> str | None:
    """The database of an API test app whose data folder is `data_dir`: None (the SQLite file in
    `data_dir`, the default) unless the running API module is on PostgreSQL, where it is a
    database of its own, the same one for the same folder (so a restarted app finds its data)."""
    if os.environ.get(BACKEND_ENV) != "postgresql":
        return None
    prefix = os.environ.get(PREFIX_ENV)
    if not prefix:
        raise RuntimeError(f"{BACKEND_ENV}=postgresql needs the postgres_session fixture")
    return create_database(prefix, key=str(Path(data_dir).resolve()))


# Redis ----------------------------------------------------------------------------------------

REDIS_URL_ENV = "GCS_PLANNER_TEST_REDIS_URL"
DEFAULT_REDIS_URL = "redis://127.0.0.1:6379/0"


def redis_url() -> str:
    return os.environ.get(REDIS_URL_ENV, DEFAULT_REDIS_URL)


def redis_unreachable_reason() -> str | None:
    """None when the Redis server answers PING; else why not (for the skip or failure)."""
    import redis

    try:
        client = redis.Redis.from_url(redis_url(), socket_connect_timeout=CONNECT_TIMEOUT_S)
        try:
            client.ping()
        finally:
            client.close()
    except redis.RedisError as exc:
        return f"Redis at {redis_url()} unreachable: {exc}"
    return None


def new_redis_prefix() -> str:
    return f"gcsp-test-{os.getpid()}-{uuid.uuid4().hex[:8]}"


def delete_redis_keys(prefix: str) -> int:
    """Delete every key of a deployment prefix (its own keys, the broker's and the results')."""
    import redis

    client = redis.Redis.from_url(redis_url(), socket_connect_timeout=CONNECT_TIMEOUT_S)
    deleted = 0
    try:
        for pattern in (f"{prefix}:*", f"{prefix}.*"):
            keys = list(client.scan_iter(match=pattern, count=1000))
            if keys:
                deleted += int(client.delete(*keys))
    finally:
        client.close()
    return deleted
