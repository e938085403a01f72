"""Alembic migrations: a database of the first (raw sqlite3) release upgrades in place with its
data; fresh databases on SQLite and PostgreSQL reach the newest revision; `gcs-planner db`."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import sqlalchemy as sa
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcs_planner.jobs.status import JobStatus, UploadStatus
from gcs_planner.storage import migrate
from gcs_planner.storage.audit import AuditEntry, AuditRepository
from gcs_planner.storage.db import Database, DatabaseURLError, database_url
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.storage.uploads import UploadRepository

FIXTURES = Path(__file__).parent / "fixtures"
RELEASE_DB = FIXTURES / "release-before-sqlalchemy.db"
RELEASE_CONTENT = json.loads((FIXTURES / "release-before-sqlalchemy.json").read_text())


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture
def release_copy(tmp_path: Path) -> Path:
    copy = tmp_path / "old" / "gcs-planner.sqlite"
    copy.parent.mkdir()
    shutil.copyfile(RELEASE_DB, copy)
    return copy


def test_the_first_release_file_is_not_migrated_yet(release_copy: Path) -> None:
    db = Database(release_copy)
    assert migrate.current_revision(db) is None
    tables = set(sa.inspect(db.engine).get_table_names())
    assert tables == {"plans", "plan_artifacts", "terrains", "uploads"}


def test_a_first_release_file_upgrades_in_place_with_its_data(release_copy: Path) -> None:
    db = Database(release_copy)
    db.create_schema()
    assert migrate.current_revision(db) == migrate.head_revision()
    assert db.journal_mode() == "wal"
    plans = PlanRepository(db)
    for plan_id, expected in RELEASE_CONTENT["plans"].items():
        record = plans.get(plan_id)
        assert record is not None and record.status == JobStatus(expected["status"])
        assert record.report is not None and record.request["algorithm"] == "ipso"
    for key, digest in RELEASE_CONTENT["artifacts"].items():
        plan_id, name = key.split("/")
        content = plans.artifact(plan_id, name)
        assert content is not None and sha256(content) == digest
    terrains = TerrainRepository(db)
    for terrain_id, expected in RELEASE_CONTENT["terrains"].items():
        stored = terrains.file(terrain_id)
        assert stored is not None and stored.filename == expected["filename"]
        assert sha256(stored.data) == expected["sha256"]
        summary = terrains.get(terrain_id)
        assert summary is not None and (summary.rows, summary.cols) == (30, 20)
    uploads = UploadRepository(db)
    for upload_id, expected in RELEASE_CONTENT["uploads"].items():
        upload = uploads.get(upload_id)
        assert upload is not None and upload.status == UploadStatus(expected["status"])
        assert (upload.plan_id, upload.vehicle) == (expected["plan_id"], expected["vehicle"])
        assert upload.timed_out is True
    # the new table works, and new plans follow the old ones (newest first)
    AuditRepository(db).record(
        AuditEntry("alice", "planner", "POST", "/v1/plans", "plan.create", None, 202, "ok")
    )
    assert AuditRepository(db).page(10, 0)[1] == 1
    plans.create("after-upgrade", {"algorithm": "pso"})
    page, total = plans.page(10, 0)
    assert total == len(RELEASE_CONTENT["plans"]) + 1 and page[0].id == "after-upgrade"


def test_upgrading_twice_changes_nothing(database_url: str) -> None:
    db = Database(database_url)
    assert migrate.current_revision(db) is None
    db.create_schema()
    PlanRepository(db).create("p", {})
    db.create_schema()
    assert migrate.current_revision(db) == migrate.head_revision() == "0003"
    assert PlanRepository(db).get("p") is not None
    db.dispose()


@settings(
    max_examples=15,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(blob=st.binary(max_size=4096), name=st.text(min_size=1, max_size=40))
def test_blobs_and_text_round_trip_exactly(database_url: str, blob: bytes, name: str) -> None:
    db = Database(database_url)
    db.create_schema()
    plans = PlanRepository(db)
    plan_id = sha256(blob + name.encode("utf-8", "surrogatepass"))
    if plans.get(plan_id) is None:
        plans.create(plan_id, {"name": name})
        assert plans.finish(plan_id, JobStatus.FEASIBLE, artifacts={"a.bin": blob})
    record = plans.get(plan_id)
    assert record is not None and record.request == {"name": name}
    assert plans.artifact(plan_id, "a.bin") == blob
    db.dispose()


def test_urls_name_the_database_without_secrets() -> None:
    url = database_url("postgresql://u:pw@db.example:5432/gcs")
    assert url.drivername == "postgresql+psycopg"
    assert "pw" not in Database("postgresql://u:pw@db.example/gcs").name
    assert database_url(Path("/srv/x.sqlite")).database == "/srv/x.sqlite"
    with pytest.raises(DatabaseURLError, match="unsupported database 'mysql'"):
        Database("mysql://u@h/db")


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs_planner", *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_db_cli_upgrades_and_reports_the_revision(release_copy: Path) -> None:
    before = run_cli("db", "current", "--db", str(release_copy))
    assert before.returncode == 0 and "revision none" in before.stdout
    upgraded = run_cli("db", "upgrade", "--db", str(release_copy))
    assert upgraded.returncode == 0, upgraded.stderr
    after = run_cli("db", "current", "--db", str(release_copy))
    assert (
        after.returncode == 0 and f"revision {migrate.head_revision()} (the newest)" in after.stdout
    )


def test_db_cli_upgrades_postgresql(database_url: str) -> None:
    result = run_cli("db", "upgrade", "--database-url", database_url)
    assert result.returncode == 0, result.stderr
    assert migrate.current_revision(Database(database_url)) == migrate.head_revision()


def test_db_cli_bad_url_and_unreachable_server() -> None:
    bad = run_cli("db", "current", "--database-url", "mysql://u@h/db")
    assert bad.returncode == 2 and "unsupported database 'mysql'" in bad.stderr
    assert "Traceback" not in bad.stderr
    down = run_cli("db", "upgrade", "--database-url", "postgresql://u:pw@127.0.0.1:1/x")
    assert down.returncode == 1 and "Traceback" not in down.stderr
    assert "pw" not in down.stderr and "127.0.0.1" in down.stderr
