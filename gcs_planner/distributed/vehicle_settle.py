"""What `gcs-planner vehicles` ends in the database for its own vehicles, so that every upload
and re-plan record reaches a final status even when a process or the broker lost its job.

- At start (`settle_interrupted`): uploads and re-plans of these vehicles still `running` were
  running in a vehicles process that stopped (this one is their only runner): failed.
- Every sweep (`fail_lost_jobs`): uploads and re-plans of these vehicles still `queued` long
  after their job's start window were never handed to a runner (the broker lost the job, or
  no vehicles process took it in time): failed. Those inside the window are left alone: their
  job is still on the vehicle's queue.
Other vehicles' records, and plans that are not re-plans, are never touched.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Collection
from datetime import UTC, datetime, timedelta

import sqlalchemy as sa

from gcs_planner.jobs.status import JobStatus, UploadStatus
from gcs_planner.storage.db import Database, utc_now_iso
from gcs_planner.storage.schema import plans, uploads

LOG = logging.getLogger(__name__)
UPLOAD_INTERRUPTED = "interrupted: `gcs-planner vehicles` stopped during the upload"
REPLAN_INTERRUPTED = "interrupted: `gcs-planner vehicles` stopped during this re-plan"
UPLOAD_LOST = "never started: its job did not reach `gcs-planner vehicles` in time"
REPLAN_LOST = "never started: its job did not reach `gcs-planner vehicles` in time"
SWEEP_MARGIN_S = 10.0  # past the start window: a job taken at its very end is running by then


def settle_interrupted(db: Database, vehicles: Collection[str]) -> tuple[int, int]:
    """Fail the running uploads and re-plans of `vehicles`; (uploads, re-plans) failed."""
    failed_uploads = _fail_uploads(db, vehicles, UploadStatus.RUNNING, None, UPLOAD_INTERRUPTED)
    failed_replans = _fail_replans(db, vehicles, JobStatus.RUNNING, None, REPLAN_INTERRUPTED)
    return failed_uploads, failed_replans


def fail_lost_jobs(
    db: Database, vehicles: Collection[str], upload_window_s: float, replan_window_s: float
) -> tuple[int, int]:
    """Fail the uploads and re-plans of `vehicles` queued for longer than their window (plus
    `SWEEP_MARGIN_S`); (uploads, re-plans) failed."""
    upload_before = _iso_ago(upload_window_s + SWEEP_MARGIN_S)
    replan_before = _iso_ago(replan_window_s + SWEEP_MARGIN_S)
    return (
        _fail_uploads(db, vehicles, UploadStatus.QUEUED, upload_before, UPLOAD_LOST),
        _fail_replans(db, vehicles, JobStatus.QUEUED, replan_before, REPLAN_LOST),
    )


def _iso_ago(seconds: float) -> str:
    return (datetime.now(UTC) - timedelta(seconds=seconds)).isoformat(timespec="milliseconds")


def _fail_uploads(
    db: Database,
    vehicles: Collection[str],
    status: UploadStatus,
    created_before: str | None,
    reason: str,
) -> int:
    if not vehicles:
        return 0
    where = [uploads.c.vehicle.in_(list(vehicles)), uploads.c.status == status.value]
    if created_before is not None:
        where.append(uploads.c.created_at < created_before)
    statement = (
        uploads.update()
        .where(*where)
        .values(status=UploadStatus.FAILED.value, error=reason, updated_at=utc_now_iso())
    )
    with db.connect() as conn:
        count = int(conn.execute(statement).rowcount)
    if count:
        LOG.warning("%d %s uploads failed: %s", count, status.value, reason)
    return count


def _fail_replans(
    db: Database,
    vehicles: Collection[str],
    status: JobStatus,
    created_before: str | None,
    reason: str,
) -> int:
    where = [plans.c.status == status.value]
    if created_before is not None:
        where.append(plans.c.created_at < created_before)
    query = sa.select(plans.c.id, plans.c.request_json).where(*where)
    with db.connect() as conn:
        rows = conn.execute(query).all()
        ids = [plan_id for plan_id, request in rows if _replan_vehicle(request) in vehicles]
        if not ids:
            return 0
        statement = (
            plans.update()
            .where(plans.c.id.in_(ids), plans.c.status == status.value)
            .values(status=JobStatus.FAILED.value, error=reason, updated_at=utc_now_iso())
        )
        count = int(conn.execute(statement).rowcount)
    if count:
        LOG.warning("%d %s re-plans failed: %s", count, status.value, reason)
    return count


def _replan_vehicle(request_json: str) -> str | None:
    """The vehicle of a re-plan's stored request; None for a plan that is not a re-plan."""
    try:
        replan = json.loads(request_json).get("replan")
    except (ValueError, AttributeError):
        return None
    vehicle = replan.get("vehicle") if isinstance(replan, dict) else None
    return vehicle if isinstance(vehicle, str) else None
