"""The Celery tasks of vehicle jobs, on each vehicle's own queue (`Names.vehicle_queue`).

API replicas send them (`vehicle_client`); only `gcs-planner vehicles` consumes those queues,
and runs each job with the process's `VehicleJobs` (attached to its Celery app with
`attach_jobs`), one job at a time per vehicle. A task's result is its reply, JSON:
`{"ok": ...}` or `{"error": {"kind", "detail", "result"}}` (`vehicle_wire`); no task raises.

Every job carries `start_by_s` (UNIX time): one taken later (the vehicles process was down
or busy, the caller has given up) is not run. A late command or mission read answers
`expired`; a late upload or re-plan is stored as failed, so its record still ends.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from gcs_planner.api.vehicle_backend import LocalVehicleOperations, VehicleOperationError
from gcs_planner.distributed.celery_app import PlannerCelery
from gcs_planner.distributed.vehicle_wire import (
    command_to_json,
    failure_to_json,
    mission_to_json,
    replan_from_json,
)
from gcs_planner.jobs.events import EventHub, record_event
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.uploads import UploadOutcome, UploadRepository

LOG = logging.getLogger(__name__)
COMMAND_TASK = "gcs_planner.vehicle.command"
DOWNLOAD_TASK = "gcs_planner.vehicle.download_mission"
UPLOAD_TASK = "gcs_planner.vehicle.upload"
REPLAN_TASK = "gcs_planner.vehicle.replan"
START_WITHIN_S = 10.0  # a command or mission read not started by then is not run
UPLOAD_START_WITHIN_S = 60.0
REPLAN_START_WITHIN_S = 30.0
NOT_HERE = "this process does not run vehicle links (only `gcs-planner vehicles` does)"
JOBS_ATTRIBUTE = "vehicle_jobs"


def register(app: PlannerCelery) -> None:
    """The vehicle tasks, by name (their bodies need `attach_jobs` to run anything)."""

    @app.task(name=COMMAND_TASK, bind=True)  # type: ignore[untyped-decorator]
    def command(
        task: Any, vehicle: str, action: str, seq: int | None, start_by_s: float
    ) -> dict[str, Any]:
        return _jobs(task.app).command(vehicle, action, seq, start_by_s)

    @app.task(name=DOWNLOAD_TASK, bind=True)  # type: ignore[untyped-decorator]
    def download_mission(task: Any, vehicle: str, start_by_s: float) -> dict[str, Any]:
        return _jobs(task.app).download_mission(vehicle, start_by_s)

    @app.task(name=UPLOAD_TASK, bind=True)  # type: ignore[untyped-decorator]
    def upload(
        task: Any,
        upload_id: str,
        vehicle: str,
        waypoints: str,
        parts: dict[str, str],
        start_by_s: float,
    ) -> dict[str, Any]:
        return _jobs(task.app).upload(upload_id, vehicle, waypoints, parts, start_by_s)

    @app.task(name=REPLAN_TASK, bind=True)  # type: ignore[untyped-decorator]
    def replan(task: Any, job: dict[str, Any], start_by_s: float) -> dict[str, Any]:
        return _jobs(task.app).replan(job, start_by_s)


def attach_jobs(app: PlannerCelery, jobs: VehicleJobs) -> None:
    setattr(app, JOBS_ATTRIBUTE, jobs)


def _jobs(app: Any) -> VehicleJobs | _NoJobs:
    jobs = getattr(app, JOBS_ATTRIBUTE, None)
    return jobs if isinstance(jobs, VehicleJobs) else _NoJobs()


class _NoJobs:
    """What a process without vehicle links answers (a worker given a vehicle queue)."""

    def _refuse(self, *args: Any) -> dict[str, Any]:
        LOG.error("a vehicle job reached a process without vehicle links")
        return failure_to_json(VehicleOperationError("not_open", NOT_HERE))

    command = download_mission = upload = replan = _refuse


class VehicleJobs:
    """The jobs of `gcs-planner vehicles`, on its own links, one at a time per vehicle."""

    def __init__(
        self,
        operations: LocalVehicleOperations,
        plans: PlanRepository,
        uploads: UploadRepository,
        hub: EventHub,
    ) -> None:
        self.operations, self.plans, self.uploads, self.hub = operations, plans, uploads, hub
        self._guard = threading.Lock()
        self._turns: dict[str, threading.Lock] = {}

    def command(
        self, vehicle: str, action: str, seq: int | None, start_by_s: float
    ) -> dict[str, Any]:
        with self._turn(vehicle):
            try:
                _require_in_time(start_by_s, "command")
                return command_to_json(self.operations.command(vehicle, action, seq))
            except VehicleOperationError as exc:
                return failure_to_json(exc)

    def download_mission(self, vehicle: str, start_by_s: float) -> dict[str, Any]:
        with self._turn(vehicle):
            try:
                _require_in_time(start_by_s, "mission read")
                return mission_to_json(self.operations.download_mission(vehicle))
            except VehicleOperationError as exc:
                return failure_to_json(exc)

    def upload(
        self,
        upload_id: str,
        vehicle: str,
        waypoints: str,
        parts: dict[str, str],
        start_by_s: float,
    ) -> dict[str, Any]:
        """Hand the stored upload to the upload runner (which stores its outcome)."""
        with self._turn(vehicle):
            config = self.operations.links.get(vehicle)
            late_s = time.time() - start_by_s
            if config is None or late_s > 0:
                why = NOT_HERE if config is None else _late(late_s, "upload")
                if self.uploads.mark_running(upload_id):
                    self.uploads.finish(upload_id, UploadOutcome(verified=False, error=why))
                return failure_to_json(VehicleOperationError("expired", why))
            self.operations.submit_upload(upload_id, config.vehicle, waypoints, parts)
            return {"ok": {"upload_id": upload_id}}

    def replan(self, job: dict[str, Any], start_by_s: float) -> dict[str, Any]:
        """Hand the stored re-plan to the re-plan runner (which stores its outcome)."""
        spec = replan_from_json(job)
        with self._turn(spec.vehicle):
            late_s = time.time() - start_by_s
            try:
                if late_s > 0:
                    raise VehicleOperationError("expired", _late(late_s, "re-plan"))
                self.operations.submit_replan(spec)
            except VehicleOperationError as exc:
                self._fail_queued(spec.plan_id, exc.detail)
                return failure_to_json(exc)
            return {"ok": {"plan_id": spec.plan_id}}

    def _fail_queued(self, plan_id: str, reason: str) -> None:
        """Fail a re-plan that has not started (one already running is the runner's)."""
        record = self.plans.get(plan_id)
        if record is None or record.status is not JobStatus.QUEUED:
            return
        if self.plans.finish(plan_id, JobStatus.FAILED, error=reason):
            finished = self.plans.get(plan_id)
            if finished is not None:
                self.hub.publish(plan_id, record_event(finished))

    @contextmanager
    def _turn(self, vehicle: str) -> Iterator[None]:
        with self._guard:
            lock = self._turns.setdefault(vehicle, threading.Lock())
        with lock:
            yield


def _require_in_time(start_by_s: float, what: str) -> None:
    late_s = time.time() - start_by_s
    if late_s > 0:
        raise VehicleOperationError("expired", _late(late_s, what))


def _late(late_s: float, what: str) -> str:
    return (
        f"the {what} was not run: `gcs-planner vehicles` took it {late_s:.1f} s after it was "
        "due (it was busy or not running)"
    )
