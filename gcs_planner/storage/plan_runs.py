"""The runs of plans on Celery workers (scale-out mode): claim, lease, progress, final result.

A worker claims a plan with one guarded UPDATE that records a fresh run token, the worker and a
lease (`lease_until`, Unix time) and counts the run (`attempts`). While the run lasts its worker
renews the lease; progress and the final result are stored only by the run whose token the plan
holds, so however often a message is delivered, exactly one final result is stored per plan.
A plan whose lease ran out (its worker died) is put back in the queue by the sweep, or taken
over by the next delivery of its message. Every UPDATE names the state it was decided on: when
another process changed the plan meanwhile, it changes nothing and says so.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import RowMapping

from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database, utc_now_iso
from gcs_planner.storage.plans import PLAN_KIND, _finite_or_none, _replace_artifacts, json_safe
from gcs_planner.storage.schema import plans

QUEUED = JobStatus.QUEUED.value
RUNNING = JobStatus.RUNNING.value


@dataclass(frozen=True)
class RunState:
    """What decides how a delivered plan message is handled (read before a guarded UPDATE)."""

    plan_id: str
    status: JobStatus
    run_token: str | None
    worker: str | None
    lease_until: float | None
    attempts: int
    cancel_requested: bool
    kind: str = PLAN_KIND

    def lease_live(self, now_s: float) -> bool:
        return self.lease_until is not None and self.lease_until > now_s


@dataclass(frozen=True)
class _Result:
    report: dict[str, Any] | None = None
    error: str | None = None
    artifacts: dict[str, bytes] | None = None
    progress: tuple[int, int, float] | None = None


@dataclass(frozen=True)
class Renewal:
    held: bool  # False: the plan is no longer this run's (finished, re-queued, taken over)
    cancel_requested: bool


def _columns() -> tuple[sa.ColumnElement[Any], ...]:
    c = plans.c
    return (
        *(c.id, c.status, c.run_token, c.worker, c.lease_until, c.attempts),
        *(c.cancel_requested, c.kind),
    )


def _state(row: RowMapping) -> RunState:
    lease_until = row["lease_until"]
    return RunState(
        plan_id=str(row["id"]),
        status=JobStatus(row["status"]),
        run_token=row["run_token"],
        worker=row["worker"],
        lease_until=None if lease_until is None else float(lease_until),
        attempts=int(row["attempts"]),
        cancel_requested=bool(row["cancel_requested"]),
        kind=str(row["kind"]),
    )


def _as_decided(state: RunState) -> list[sa.ColumnElement[bool]]:
    """The WHERE clause of an UPDATE decided on `state`: the plan is still exactly so."""
    c = plans.c
    token = c.run_token.is_(None) if state.run_token is None else c.run_token == state.run_token
    return [c.id == state.plan_id, c.status == state.status.value, token]


def _report_json(report: dict[str, Any] | None) -> str | None:
    return None if report is None else json.dumps(json_safe(report), allow_nan=False)


def _lease_out(now_s: float) -> sa.ColumnElement[bool]:
    return sa.or_(plans.c.lease_until.is_(None), plans.c.lease_until <= now_s)


# Re-plans run in `gcs-planner vehicles` (their jobs are on the vehicle's queue, without a lease),
# which settles its own (`distributed.vehicle_settle`): the sweep must never enqueue them as plans.
_NOT_A_REPLAN = plans.c.kind == PLAN_KIND


class PlanRunRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def state(self, plan_id: str) -> RunState | None:
        with self.db.connect() as conn:
            query = sa.select(*_columns()).where(plans.c.id == plan_id)
            row = conn.execute(query).mappings().first()
        return None if row is None else _state(row)

    def start_run(self, state: RunState, token: str, worker: str, lease_s: float) -> bool:
        """Queued (not asked to cancel), or running under a run taken for dead -> running under
        this run: a new token, worker and lease, one more attempt, progress from zero."""
        values = {
            "status": RUNNING,
            "run_token": token,
            "worker": worker,
            "lease_until": time.time() + lease_s,
            "attempts": plans.c.attempts + 1,
            "progress_iteration": 0,
            "progress_of": 0,
            "progress_best_cost": None,
            "updated_at": utc_now_iso(),
        }
        guard = [*_as_decided(state), plans.c.cancel_requested.is_(sa.false())]
        return self._update(guard, values)

    def end_unstarted(self, state: RunState, status: JobStatus, error: str) -> bool:
        """End a plan no run holds any more (queued, or running under a dead run) as decided."""
        return self._end(state.plan_id, _as_decided(state), status, _Result(error=error))

    def end_queued(self, plan_id: str, status: JobStatus, error: str) -> bool:
        """End a plan that is still queued (its cancel, before any worker started it)."""
        guard = [plans.c.id == plan_id, plans.c.status == QUEUED]
        return self._end(plan_id, guard, status, _Result(error=error))

    def renew_lease(self, plan_id: str, token: str, lease_s: float) -> Renewal:
        c = plans.c
        with self.db.connect() as conn:
            held = conn.execute(
                plans.update()
                .where(c.id == plan_id, c.status == RUNNING, c.run_token == token)
                .values(lease_until=time.time() + lease_s)
            ).rowcount
            cancel = conn.execute(sa.select(c.cancel_requested).where(c.id == plan_id)).scalar()
        return Renewal(held=bool(held), cancel_requested=bool(cancel))

    def update_progress(
        self, plan_id: str, token: str, iteration: int, of: int, best_cost: float | None
    ) -> bool:
        """Record a step of this run; a step older than the one stored is ignored."""
        c = plans.c
        guard = [
            c.id == plan_id,
            c.status == RUNNING,
            c.run_token == token,
            c.progress_iteration <= iteration,
        ]
        values = {
            "progress_iteration": iteration,
            "progress_of": of,
            "progress_best_cost": _finite_or_none(best_cost),
            "updated_at": utc_now_iso(),
        }
        return self._update(guard, values)

    def finish_run(
        self,
        plan_id: str,
        token: str,
        status: JobStatus,
        report: dict[str, Any] | None = None,
        error: str | None = None,
        artifacts: dict[str, bytes] | None = None,
        progress: tuple[int, int, float] | None = None,
    ) -> bool:
        """Store this run's final result, atomically with its artifacts and last step; False
        (nothing stored) when the plan is no longer this run's."""
        c = plans.c
        guard = [c.id == plan_id, c.status == RUNNING, c.run_token == token]
        return self._end(plan_id, guard, status, _Result(report, error, artifacts, progress))

    def expired_runs(self) -> list[RunState]:
        """Running plans whose lease ran out: their worker is gone (or cut off)."""
        where = [plans.c.status == RUNNING, _lease_out(time.time()), _NOT_A_REPLAN]
        with self.db.connect() as conn:
            query = sa.select(*_columns()).where(*where).order_by(plans.c.seq)
            rows = conn.execute(query).mappings()
            return [_state(row) for row in rows]

    def requeue_expired(self, state: RunState) -> bool:
        """Back to the queue, as decided on `state`, if its lease is still out."""
        values = {
            "status": QUEUED,
            "run_token": None,
            "worker": None,
            "lease_until": None,
            "progress_iteration": 0,
            "progress_of": 0,
            "progress_best_cost": None,
            "updated_at": utc_now_iso(),
        }
        return self._update([*_as_decided(state), _lease_out(time.time())], values)

    def queued_before(self, updated_before: str) -> list[RunState]:
        """Queued plans last changed before the ISO time `updated_before`, oldest first."""
        c = plans.c
        where = [c.status == QUEUED, c.updated_at < updated_before, _NOT_A_REPLAN]
        with self.db.connect() as conn:
            rows = conn.execute(sa.select(*_columns()).where(*where).order_by(c.seq)).mappings()
            return [_state(row) for row in rows]

    def _update(self, guard: list[sa.ColumnElement[bool]], values: dict[str, Any]) -> bool:
        with self.db.connect() as conn:
            return bool(conn.execute(plans.update().where(*guard).values(**values)).rowcount)

    def _end(
        self,
        plan_id: str,
        guard: list[sa.ColumnElement[bool]],
        status: JobStatus,
        result: _Result,
    ) -> bool:
        final = JobStatus(status)
        if not final.finished:
            raise ValueError(f"not a final status: {status}")
        report = result.report
        values: dict[str, Any] = {
            "status": final.value,
            "report_json": _report_json(report),
            "error": result.error,
            "lease_until": None,
            "updated_at": utc_now_iso(),
        }
        if result.progress is not None:  # the job's last step: its final message may be unsent
            iteration, of, best_cost = result.progress
            values.update(
                progress_iteration=iteration,
                progress_of=of,
                progress_best_cost=_finite_or_none(best_cost),
            )
        with self.db.connect() as conn:
            changed = bool(conn.execute(plans.update().where(*guard).values(**values)).rowcount)
            if changed and result.artifacts:
                _replace_artifacts(conn, plan_id, result.artifacts)
        return changed
