"""The audit trail: one row per write request (who, what, when, which vehicle, outcome)."""

from __future__ import annotations

from dataclasses import dataclass

import sqlalchemy as sa

from gcs_planner.storage.db import Database, utc_now_iso
from gcs_planner.storage.schema import audit


@dataclass(frozen=True)
class AuditEntry:
    actor: str  # the token's name; "anonymous" without one
    role: str  # the role the request was allowed (or refused) as
    method: str
    path: str
    action: str  # e.g. "plan.create", "vehicle.command"
    vehicle: str | None
    status_code: int
    outcome: str  # "ok", "refused", "invalid", "error"
    at: str = ""  # set on insert when empty


class AuditRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def record(self, entry: AuditEntry) -> None:
        with self.db.connect() as conn:
            conn.execute(
                audit.insert().values(
                    at=entry.at or utc_now_iso(),
                    actor=entry.actor,
                    role=entry.role,
                    method=entry.method,
                    path=entry.path,
                    action=entry.action,
                    vehicle=entry.vehicle,
                    status_code=entry.status_code,
                    outcome=entry.outcome,
                )
            )

    def page(
        self, limit: int, offset: int, vehicle: str | None = None
    ) -> tuple[list[AuditEntry], int]:
        """Newest first, optionally one vehicle's; one page and the total count."""
        where = [audit.c.vehicle == vehicle] if vehicle is not None else []
        count = sa.select(sa.func.count()).select_from(audit).where(*where)
        query = (
            sa.select(audit).where(*where).order_by(audit.c.seq.desc()).limit(limit).offset(offset)
        )
        with self.db.connect() as conn:
            total = int(conn.execute(count).scalar_one())
            rows = conn.execute(query).mappings().all()
        entries = [
            AuditEntry(
                actor=row["actor"],
                role=row["role"],
                method=row["method"],
                path=row["path"],
                action=row["action"],
                vehicle=row["vehicle"],
                status_code=int(row["status_code"]),
                outcome=row["outcome"],
                at=row["at"],
            )
            for row in rows
        ]
        return entries, total
