"""The uploads and terrains tables."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from gcs_planner.jobs.status import UploadStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.terrains import TerrainRecord, TerrainRepository
from gcs_planner.storage.uploads import (
    UPLOAD_INTERRUPTED_REASON,
    UploadOutcome,
    UploadRepository,
)


@pytest.fixture
def db(database_url: str) -> Iterator[Database]:
    database = Database(database_url)
    database.create_schema()
    PlanRepository(database).create("plan", {})
    yield database
    database.dispose()


def test_upload_lifecycle_keeps_the_readback(db: Database) -> None:
    uploads = UploadRepository(db)
    uploads.create("u1", "plan", "copter")
    record = uploads.get("u1")
    assert record is not None and record.status == UploadStatus.QUEUED
    assert uploads.mark_running("u1")
    assert not uploads.mark_running("u1")
    readback = {"matches": True, "items_sent": 4, "items_read": 4, "skipped_seqs": [0]}
    uploads.finish("u1", UploadOutcome(verified=True, items_sent=4, readback=readback))
    record = uploads.get("u1")
    assert record is not None and record.status == UploadStatus.VERIFIED
    assert record.readback == readback and record.items_sent == 4


def test_a_refused_upload_keeps_its_ack(db: Database) -> None:
    uploads = UploadRepository(db)
    uploads.create("u1", "plan", "copter")
    uploads.finish("u1", UploadOutcome(verified=False, ack_code=4, ack_name="NO_SPACE", error="x"))
    record = uploads.get("u1")
    assert record is not None and record.status == UploadStatus.FAILED
    assert (record.ack_code, record.ack_name, record.timed_out) == (4, "NO_SPACE", False)


def test_restart_fails_unfinished_uploads(db: Database) -> None:
    uploads = UploadRepository(db)
    uploads.create("u1", "plan", "a")
    uploads.create("u2", "plan", "a")
    uploads.mark_running("u2")
    uploads.create("u3", "plan", "a")
    uploads.finish("u3", UploadOutcome(verified=True))
    assert uploads.recover_after_restart() == 2
    for upload_id in ("u1", "u2"):
        record = uploads.get(upload_id)
        assert record is not None and record.status == UploadStatus.FAILED
        assert record.error == UPLOAD_INTERRUPTED_REASON
    record = uploads.get("u3")
    assert record is not None and record.status == UploadStatus.VERIFIED


def test_terrain_round_trip(db: Database) -> None:
    terrains = TerrainRepository(db)
    record = TerrainRecord("t1", "2026-01-01T00:00:00", "dem.npy", 30.0, 3, 4, 30.0, 30.0, 1, 9)
    terrains.create(record, b"file bytes")
    assert terrains.get("t1") == record
    stored = terrains.file("t1")
    assert stored is not None and stored.data == b"file bytes" and stored.cell_size_m == 30.0
    assert terrains.get("nope") is None and terrains.file("nope") is None
