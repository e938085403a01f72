"""Mission uploads to configured vehicles (`UploadStatus`): `queued` -> `running` -> `verified` or
`failed`."""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass
from typing import Any

from gcs_planner.jobs.status import UploadStatus
from gcs_planner.storage.db import Database, utc_now_iso

UPLOAD_INTERRUPTED_REASON = "interrupted: the server stopped during the upload"


@dataclass(frozen=True)
class UploadRecord:
    id: str
    plan_id: str
    vehicle: str
    created_at: str
    updated_at: str
    status: UploadStatus
    ack_code: int | None
    ack_name: str | None
    timed_out: bool
    error: str | None
    items_sent: int | None
    readback: dict[str, Any] | None


@dataclass(frozen=True)
class UploadOutcome:
    """What an upload attempt ended with."""

    verified: bool
    ack_code: int | None = None
    ack_name: str | None = None
    timed_out: bool = False
    error: str | None = None
    items_sent: int | None = None
    readback: dict[str, Any] | None = None


class UploadRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, upload_id: str, plan_id: str, vehicle: str) -> None:
        now = utc_now_iso()
        with self.db.connect() as conn:
            conn.execute(
                "INSERT INTO uploads (id, plan_id, vehicle, created_at, updated_at, status)"
                " VALUES (?, ?, ?, ?, ?, ?)",
                (upload_id, plan_id, vehicle, now, now, UploadStatus.QUEUED),
            )

    def get(self, upload_id: str) -> UploadRecord | None:
        with self.db.connect() as conn:
            row = conn.execute("SELECT * FROM uploads WHERE id = ?", (upload_id,)).fetchone()
        return None if row is None else _record(row)

    def mark_running(self, upload_id: str) -> bool:
        with self.db.connect() as conn:
            changed = conn.execute(
                "UPDATE uploads SET status = ?, updated_at = ? WHERE id = ? AND status = ?",
                (UploadStatus.RUNNING, utc_now_iso(), upload_id, UploadStatus.QUEUED),
            ).rowcount
        return bool(changed)

    def finish(self, upload_id: str, outcome: UploadOutcome) -> None:
        status = UploadStatus.VERIFIED if outcome.verified else UploadStatus.FAILED
        with self.db.connect() as conn:
            conn.execute(
                "UPDATE uploads SET status = ?, ack_code = ?, ack_name = ?, timed_out = ?,"
                " error = ?, items_sent = ?, readback_json = ?, updated_at = ? WHERE id = ?",
                (
                    status,
                    outcome.ack_code,
                    outcome.ack_name,
                    int(outcome.timed_out),
                    outcome.error,
                    outcome.items_sent,
                    json.dumps(outcome.readback) if outcome.readback is not None else None,
                    utc_now_iso(),
                    upload_id,
                ),
            )

    def recover_after_restart(self) -> int:
        """Fail uploads that were queued or running when the server stopped; return how many."""
        with self.db.connect() as conn:
            return conn.execute(
                "UPDATE uploads SET status = ?, error = ?, updated_at = ? WHERE status IN (?, ?)",
                (
                    UploadStatus.FAILED,
                    UPLOAD_INTERRUPTED_REASON,
                    utc_now_iso(),
                    UploadStatus.QUEUED,
                    UploadStatus.RUNNING,
                ),
            ).rowcount


def _record(row: sqlite3.Row) -> UploadRecord:
    return UploadRecord(
        id=row["id"],
        plan_id=row["plan_id"],
        vehicle=row["vehicle"],
        created_at=row["created_at"],
        updated_at=row["updated_at"],
        status=UploadStatus(row["status"]),
        ack_code=row["ack_code"],
        ack_name=row["ack_name"],
        timed_out=bool(row["timed_out"]),
        error=row["error"],
        items_sent=row["items_sent"],
        readback=json.loads(row["readback_json"]) if row["readback_json"] else None,
    )
