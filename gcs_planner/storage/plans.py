"""Plans and their artifacts (exports, plot) in SQLite, with the status transitions of a plan job.

Statuses (`JobStatus`): `queued` -> `running` -> one of `feasible`, `infeasible`, `failed`,
`cancelled`; a plan whose worker died goes back to `queued` once. Every transition is a guarded
UPDATE, so a late progress message never reopens a finished plan.
"""

from __future__ import annotations

import json
import math
import sqlite3
from dataclasses import dataclass
from typing import Any

from gcs_planner.jobs.status import ACTIVE_STATUSES, JobStatus
from gcs_planner.jobs.status import FINAL_STATUSES as FINAL_STATUSES  # re-exported for the API
from gcs_planner.storage.db import Database, utc_now_iso

INTERRUPTED_REASON = "interrupted: the server stopped while this plan was running"


@dataclass(frozen=True)
class PlanRecord:
    id: str
    created_at: str
    updated_at: str
    status: JobStatus
    request: dict[str, Any]
    progress_iteration: int
    progress_of: int
    progress_best_cost: float | None
    cancel_requested: bool
    report: dict[str, Any] | None
    error: str | None
    artifacts: tuple[str, ...]

    @property
    def finished(self) -> bool:
        return self.status.finished


def _finite_or_none(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def json_safe(value: Any) -> Any:
    """A copy of a JSON-like value with NaN/inf floats replaced by None (strict JSON)."""
    if isinstance(value, float):
        return _finite_or_none(value)
    if isinstance(value, dict):
        return {str(key): json_safe(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(item) for item in value]
    return value


class PlanRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, plan_id: str, request: dict[str, Any]) -> None:
        now = utc_now_iso()
        with self.db.connect() as conn:
            conn.execute(
                "INSERT INTO plans (id, created_at, updated_at, status, request_json)"
                " VALUES (?, ?, ?, ?, ?)",
                (plan_id, now, now, JobStatus.QUEUED, json.dumps(request)),
            )

    def get(self, plan_id: str) -> PlanRecord | None:
        with self.db.connect() as conn:
            row = conn.execute("SELECT * FROM plans WHERE id = ?", (plan_id,)).fetchone()
            if row is None:
                return None
            names = conn.execute(
                "SELECT name FROM plan_artifacts WHERE plan_id = ? ORDER BY name", (plan_id,)
            ).fetchall()
        return _record(row, tuple(str(name[0]) for name in names))

    def page(self, limit: int, offset: int) -> tuple[list[PlanRecord], int]:
        """Newest first; returns one page and the total count."""
        with self.db.connect() as conn:
            total = int(conn.execute("SELECT count(*) FROM plans").fetchone()[0])
            rows = conn.execute(
                "SELECT * FROM plans ORDER BY seq DESC LIMIT ? OFFSET ?", (limit, offset)
            ).fetchall()
        return [_record(row, ()) for row in rows], total

    def count_active(self) -> int:
        with self.db.connect() as conn:
            row = conn.execute(
                "SELECT count(*) FROM plans WHERE status IN (?, ?)", ACTIVE_STATUSES
            ).fetchone()
        return int(row[0])

    def mark_running(self, plan_id: str) -> bool:
        return self._update(
            plan_id, "status = ?", (JobStatus.RUNNING,), allowed=(JobStatus.QUEUED,)
        )

    def requeue(self, plan_id: str) -> bool:
        """Put an active plan back in the queue with its progress reset (its worker died)."""
        return self._update(
            plan_id,
            "status = ?, progress_iteration = 0, progress_of = 0, progress_best_cost = NULL",
            (JobStatus.QUEUED,),
            allowed=ACTIVE_STATUSES,
        )

    def update_progress(
        self, plan_id: str, iteration: int, of: int, best_cost: float | None
    ) -> bool:
        """Record a step of an active plan; a step older than the one stored is ignored."""
        with self.db.connect() as conn:
            changed = conn.execute(
                "UPDATE plans SET status = ?, progress_iteration = ?, progress_of = ?,"
                " progress_best_cost = ?, updated_at = ?"
                " WHERE id = ? AND status IN (?, ?) AND progress_iteration <= ?",
                (
                    JobStatus.RUNNING,
                    iteration,
                    of,
                    _finite_or_none(best_cost),
                    utc_now_iso(),
                    plan_id,
                    *ACTIVE_STATUSES,
                    iteration,
                ),
            ).rowcount
        return bool(changed)

    def finish(
        self,
        plan_id: str,
        status: JobStatus,
        report: dict[str, Any] | None = None,
        error: str | None = None,
        artifacts: dict[str, bytes] | None = None,
    ) -> bool:
        """Move an active plan to a final status, storing its report and artifacts atomically."""
        if not JobStatus(status).finished:
            raise ValueError(f"not a final status: {status}")
        report_json = json.dumps(json_safe(report), allow_nan=False) if report is not None else None
        with self.db.connect() as conn:
            changed = conn.execute(
                "UPDATE plans SET status = ?, report_json = ?, error = ?, updated_at = ?"
                " WHERE id = ? AND status IN (?, ?)",
                (status, report_json, error, utc_now_iso(), plan_id, *ACTIVE_STATUSES),
            ).rowcount
            if changed and artifacts:
                conn.executemany(
                    "INSERT OR REPLACE INTO plan_artifacts (plan_id, name, content)"
                    " VALUES (?, ?, ?)",
                    [(plan_id, name, content) for name, content in artifacts.items()],
                )
        return bool(changed)

    def request_cancel(self, plan_id: str) -> bool:
        return self._update(plan_id, "cancel_requested = 1", (), allowed=ACTIVE_STATUSES)

    def cancel_requested(self, plan_id: str) -> bool:
        with self.db.connect() as conn:
            row = conn.execute(
                "SELECT cancel_requested FROM plans WHERE id = ?", (plan_id,)
            ).fetchone()
        return row is None or bool(row[0])

    def artifact(self, plan_id: str, name: str) -> bytes | None:
        with self.db.connect() as conn:
            row = conn.execute(
                "SELECT content FROM plan_artifacts WHERE plan_id = ? AND name = ?",
                (plan_id, name),
            ).fetchone()
        return None if row is None else bytes(row[0])

    def recover_after_restart(self) -> list[PlanRecord]:
        """Fail plans that were running, cancel queued ones asked to; return those to re-queue."""
        now = utc_now_iso()
        with self.db.connect() as conn:
            conn.execute(
                "UPDATE plans SET status = ?, error = ?, updated_at = ? WHERE status = ?",
                (JobStatus.FAILED, INTERRUPTED_REASON, now, JobStatus.RUNNING),
            )
            conn.execute(
                "UPDATE plans SET status = ?, error = ?, updated_at = ?"
                " WHERE status = ? AND cancel_requested = 1",
                (JobStatus.CANCELLED, "cancelled before it started", now, JobStatus.QUEUED),
            )
            rows = conn.execute(
                "SELECT * FROM plans WHERE status = ? ORDER BY seq", (JobStatus.QUEUED,)
            ).fetchall()
        return [_record(row, ()) for row in rows]

    def _update(
        self,
        plan_id: str,
        assignments: str,
        values: tuple[Any, ...],
        allowed: tuple[JobStatus, ...],
    ) -> bool:
        marks = ", ".join("?" for _ in allowed)
        with self.db.connect() as conn:
            changed = conn.execute(
                f"UPDATE plans SET {assignments}, updated_at = ?"
                f" WHERE id = ? AND status IN ({marks})",
                (*values, utc_now_iso(), plan_id, *allowed),
            ).rowcount
        return bool(changed)


def _record(row: sqlite3.Row, artifacts: tuple[str, ...]) -> PlanRecord:
    return PlanRecord(
        id=row["id"],
        created_at=row["created_at"],
        updated_at=row["updated_at"],
        status=JobStatus(row["status"]),
        request=json.loads(row["request_json"]),
        progress_iteration=int(row["progress_iteration"]),
        progress_of=int(row["progress_of"]),
        progress_best_cost=_finite_or_none(row["progress_best_cost"]),
        cancel_requested=bool(row["cancel_requested"]),
        report=json.loads(row["report_json"]) if row["report_json"] else None,
        error=row["error"],
        artifacts=artifacts,
    )
