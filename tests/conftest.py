"""Fixtures shared by the whole suite: the real PostgreSQL server and the database parameter.

`database_url` runs a test once on a SQLite file and once on a PostgreSQL database of its own.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

from tests import services

# CI (CI=true) draws the same hypothesis examples on every run, so a red CI can be reproduced and
# is never a coin toss; a developer's run keeps exploring new examples.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(scope="session")
def postgres_session() -> Iterator[str]:
    """The session's database-name prefix on the real server; its databases are dropped at the
    end. Skips (printing why) when the server is unreachable, fails under REQUIRE_SERVICES."""
    reason = services.unreachable_reason()
    if reason is not None:
        if services.services_required():
            pytest.fail(f"{reason} ({services.REQUIRE_ENV}=1: services must be up)")
        pytest.skip(reason)
    prefix = services.new_prefix()
    previous = os.environ.get(services.PREFIX_ENV)
    os.environ[services.PREFIX_ENV] = prefix
    try:
        yield prefix
    finally:
        if previous is None:
            os.environ.pop(services.PREFIX_ENV, None)
        else:
            os.environ[services.PREFIX_ENV] = previous
        services.drop_databases(prefix)


@pytest.fixture(params=services.BACKENDS)
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """A fresh, empty database: a SQLite file in `tmp_path`, or a new PostgreSQL database."""
    if request.param == "sqlite":
        return str(tmp_path / "db" / "gcs-planner.sqlite")
    prefix: str = request.getfixturevalue("postgres_session")
    return services.create_database(prefix)


@pytest.fixture
def redis_prefix() -> Iterator[str]:
    """A key prefix of its own on the real Redis server (`GCS_PLANNER_REDIS_PREFIX`), whose keys
    are deleted after the test. Skips (printing why) when Redis is unreachable, fails under
    REQUIRE_SERVICES."""
    reason = services.redis_unreachable_reason()
    if reason is not None:
        if services.services_required():
            pytest.fail(f"{reason} ({services.REQUIRE_ENV}=1: services must be up)")
        pytest.skip(reason)
    prefix = services.new_redis_prefix()
    try:
        yield prefix
    finally:
        services.delete_redis_keys(prefix)


@pytest.fixture
def postgres_url(postgres_session: str) -> str:
    """A fresh, empty PostgreSQL database (the database scale-out deployments run on), for the
    process-level tests that need not run twice; the storage they use runs on both databases."""
    return services.create_database(postgres_session)
