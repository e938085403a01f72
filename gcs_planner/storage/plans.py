"""Plans and their artifacts (exports, plot), with the status transitions of a plan job.

Statuses (`JobStatus`): `queued` -> `running` -> one of `feasible`, `infeasible`, `failed`,
`cancelled`; a plan whose worker died goes back to `queued` once. Every transition is a guarded
UPDATE, so a late progress message never reopens a finished plan.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection, RowMapping

from gcs_planner.jobs.status import ACTIVE_STATUSES, JobStatus
from gcs_planner.jobs.status import FINAL_STATUSES as FINAL_STATUSES  # re-exported for the API
from gcs_planner.storage.db import Database, utc_now_iso
from gcs_planner.storage.schema import plan_artifacts, plans

INTERRUPTED_REASON = "interrupted: the server stopped while this plan was running"
ACTIVE = tuple(status.value for status in ACTIVE_STATUSES)
PLAN_KIND = "plan"  # run by the worker pool, or the plan workers of scale-out mode
REPLAN_KIND = "replan"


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


def plan_kind(request: dict[str, Any]) -> str:
    """"replan": a re-plan of a flying vehicle (run where its link is); else "plan"."""
    return REPLAN_KIND if "replan" in request else PLAN_KIND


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
                plans.insert().values(
                    id=plan_id,
                    created_at=now,
                    updated_at=now,
                    status=JobStatus.QUEUED.value,
                    request_json=json.dumps(request),
                    kind=plan_kind(request),
                )
            )

    def get(self, plan_id: str) -> PlanRecord | None:
        with self.db.connect() as conn:
            row = conn.execute(sa.select(plans).where(plans.c.id == plan_id)).mappings().first()
            if row is None:
                return None
            names = conn.execute(
                sa.select(plan_artifacts.c.name)
                .where(plan_artifacts.c.plan_id == plan_id)
                .order_by(plan_artifacts.c.name)
            ).scalars()
            return _record(row, tuple(str(name) for name in names))

    def page(self, limit: int, offset: int) -> tuple[list[PlanRecord], int]:
        """Newest first; returns one page and the total count."""
        with self.db.connect() as conn:
            total = int(conn.execute(sa.select(sa.func.count()).select_from(plans)).scalar_one())
            rows = conn.execute(
                sa.select(plans).order_by(plans.c.seq.desc()).limit(limit).offset(offset)
            ).mappings()
            return [_record(row, ()) for row in rows], total

    def count_active(self) -> int:
        query = sa.select(sa.func.count()).select_from(plans).where(plans.c.status.in_(ACTIVE))
        with self.db.connect() as conn:
            return int(conn.execute(query).scalar_one())

    def count_by_status(self, statuses: tuple[str, ...]) -> dict[str, int]:
        """How many plans have each of `statuses` (0 for none)."""
        query = (
            sa.select(plans.c.status, sa.func.count())
            .where(plans.c.status.in_(statuses))
            .group_by(plans.c.status)
        )
        with self.db.connect() as conn:
            counts = {str(status): int(count) for status, count in conn.execute(query)}
        return {status: counts.get(status, 0) for status in statuses}

    def mark_running(self, plan_id: str) -> bool:
        return self._update(
            plan_id, {"status": JobStatus.RUNNING.value}, allowed=(JobStatus.QUEUED.value,)
        )

    def requeue(self, plan_id: str) -> bool:
        """Put an active plan back in the queue with its progress reset (its worker died)."""
        values = {
            "status": JobStatus.QUEUED.value,
            "progress_iteration": 0,
            "progress_of": 0,
            "progress_best_cost": None,
        }
        return self._update(plan_id, values, allowed=ACTIVE)

    def update_progress(
        self, plan_id: str, iteration: int, of: int, best_cost: float | None
    ) -> bool:
        """Record a step of an active plan; a step older than the one stored is ignored."""
        statement = (
            plans.update()
            .where(
                plans.c.id == plan_id,
                plans.c.status.in_(ACTIVE),
                plans.c.progress_iteration <= iteration,
            )
            .values(
                status=JobStatus.RUNNING.value,
                progress_iteration=iteration,
                progress_of=of,
                progress_best_cost=_finite_or_none(best_cost),
                updated_at=utc_now_iso(),
            )
        )
        with self.db.connect() as conn:
            return bool(conn.execute(statement).rowcount)

    def finish(
        self,
        plan_id: str,
        status: JobStatus,
        report: dict[str, Any] | None = None,
        error: str | None = None,
        artifacts: dict[str, bytes] | None = None,
    ) -> bool:
        """Move an active plan to a final status, storing its report and artifacts atomically."""
        final = JobStatus(status)
        if not final.finished:
            raise ValueError(f"not a final status: {status}")
        report_json = json.dumps(json_safe(report), allow_nan=False) if report is not None else None
        statement = (
            plans.update()
            .where(plans.c.id == plan_id, plans.c.status.in_(ACTIVE))
            .values(
                status=final.value, report_json=report_json, error=error, updated_at=utc_now_iso()
            )
        )
        with self.db.connect() as conn:
            changed = bool(conn.execute(statement).rowcount)
            if changed and artifacts:
                _replace_artifacts(conn, plan_id, artifacts)
        return changed

    def request_cancel(self, plan_id: str) -> bool:
        return self._update(plan_id, {"cancel_requested": True}, allowed=ACTIVE)

    def cancel_requested(self, plan_id: str) -> bool:
        query = sa.select(plans.c.cancel_requested).where(plans.c.id == plan_id)
        with self.db.connect() as conn:
            requested = conn.execute(query).scalar_one_or_none()
        return requested is None or bool(requested)

    def artifact(self, plan_id: str, name: str) -> bytes | None:
        query = sa.select(plan_artifacts.c.content).where(
            plan_artifacts.c.plan_id == plan_id, plan_artifacts.c.name == name
        )
        return self.db.fetch_blob(query)

    def recover_after_restart(self) -> list[PlanRecord]:
        """Fail plans that were running, cancel queued ones asked to; return those to re-queue."""
        now = utc_now_iso()
        queued = JobStatus.QUEUED.value
        with self.db.connect() as conn:
            conn.execute(
                plans.update()
                .where(plans.c.status == JobStatus.RUNNING.value)
                .values(status=JobStatus.FAILED.value, error=INTERRUPTED_REASON, updated_at=now)
            )
            conn.execute(
                plans.update()
                .where(plans.c.status == queued, plans.c.cancel_requested.is_(sa.true()))
                .values(
                    status=JobStatus.CANCELLED.value,
                    error="cancelled before it started",
                    updated_at=now,
                )
            )
            rows = conn.execute(
                sa.select(plans).where(plans.c.status == queued).order_by(plans.c.seq)
            ).mappings()
            return [_record(row, ()) for row in rows]

    def _update(self, plan_id: str, values: dict[str, Any], allowed: tuple[str, ...]) -> bool:
        statement = (
            plans.update()
            .where(plans.c.id == plan_id, plans.c.status.in_(allowed))
            .values(**values, updated_at=utc_now_iso())
        )
        with self.db.connect() as conn:
            return bool(conn.execute(statement).rowcount)


def _replace_artifacts(conn: Connection, plan_id: str, artifacts: dict[str, bytes]) -> None:
    conn.execute(
        plan_artifacts.delete().where(
            plan_artifacts.c.plan_id == plan_id, plan_artifacts.c.name.in_(list(artifacts))
        )
    )
    conn.execute(
        plan_artifacts.insert(),
        [{"plan_id": plan_id, "name": name, "content": data} for name, data in artifacts.items()],
    )


def _record(row: RowMapping, artifacts: tuple[str, ...]) -> PlanRecord:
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
