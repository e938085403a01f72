"""Mission uploads to configured vehicles (`UploadStatus`): `queued` -> `running` -> `verified` or
`failed`."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import RowMapping

from gcs_planner.jobs.status import UploadStatus
from gcs_planner.storage.db import Database, utc_now_iso
from gcs_planner.storage.schema import uploads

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
                uploads.insert().values(
                    id=upload_id,
                    plan_id=plan_id,
                    vehicle=vehicle,
                    created_at=now,
                    updated_at=now,
                    status=UploadStatus.QUEUED.value,
                )
            )

    def get(self, upload_id: str) -> UploadRecord | None:
        with self.db.connect() as conn:
            row = (
                conn.execute(sa.select(uploads).where(uploads.c.id == upload_id)).mappings().first()
            )
        return None if row is None else _record(row)

    def mark_running(self, upload_id: str) -> bool:
        statement = (
            uploads.update()
            .where(uploads.c.id == upload_id, uploads.c.status == UploadStatus.QUEUED.value)
            .values(status=UploadStatus.RUNNING.value, updated_at=utc_now_iso())
        )
        with self.db.connect() as conn:
            return bool(conn.execute(statement).rowcount)

    def finish(self, upload_id: str, outcome: UploadOutcome) -> None:
        status = UploadStatus.VERIFIED if outcome.verified else UploadStatus.FAILED
        readback = json.dumps(outcome.readback) if outcome.readback is not None else None
        statement = (
            uploads.update()
            .where(uploads.c.id == upload_id)
            .values(
                status=status.value,
                ack_code=outcome.ack_code,
                ack_name=outcome.ack_name,
                timed_out=outcome.timed_out,
                error=outcome.error,
                items_sent=outcome.items_sent,
                readback_json=readback,
                updated_at=utc_now_iso(),
            )
        )
        with self.db.connect() as conn:
            conn.execute(statement)

    def last_verified(self, vehicle: str, plan_id: str | None = None) -> UploadRecord | None:
        """The newest verified upload to `vehicle` (of `plan_id` only, when given)."""
        query = sa.select(uploads).where(
            uploads.c.vehicle == vehicle, uploads.c.status == UploadStatus.VERIFIED.value
        )
        if plan_id is not None:
            query = query.where(uploads.c.plan_id == plan_id)
        query = query.order_by(uploads.c.updated_at.desc(), uploads.c.seq.desc()).limit(1)
        with self.db.connect() as conn:
            row = conn.execute(query).mappings().first()
        return None if row is None else _record(row)

    def recover_after_restart(self) -> int:
        """Fail uploads that were queued or running when the server stopped; return how many."""
        unfinished = (UploadStatus.QUEUED.value, UploadStatus.RUNNING.value)
        statement = (
            uploads.update()
            .where(uploads.c.status.in_(unfinished))
            .values(
                status=UploadStatus.FAILED.value,
                error=UPLOAD_INTERRUPTED_REASON,
                updated_at=utc_now_iso(),
            )
        )
        with self.db.connect() as conn:
            return int(conn.execute(statement).rowcount)


def _record(row: RowMapping) -> UploadRecord:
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
