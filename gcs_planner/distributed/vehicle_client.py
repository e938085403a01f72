"""The vehicle operations of an API replica in scale-out mode: each is a Celery task on the
vehicle's queue, run by `gcs-planner vehicles` (`vehicle_tasks`).

A command or a mission read waits for its reply, at most the job's start window plus what
the job itself may take; no reply by then is `no_answer` (504). Uploads and re-plans are
stored first (queued) and only handed over: their outcome is stored by the vehicles process.
A vehicle that no vehicles process publishes (`MirroredVehicle.published`) is not sent jobs:
commands and mission reads answer `not_open` (503) at once, and an upload or re-plan is
stored as failed, as one on a link that is not open would end. A broker that cannot be
reached is `broker` (503), and the upload or re-plan it was for is stored as failed.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import redis
from kombu.exceptions import OperationalError

from gcs_planner.api.vehicle_backend import (
    CHECK_LOCK_TIMEOUT_S,
    EventPublisher,
    FlownMission,
    VehicleOperationError,
)
from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.distributed.celery_app import make_celery
from gcs_planner.distributed.vehicle_mirror import MirroredVehicles
from gcs_planner.distributed.vehicle_tasks import (
    COMMAND_TASK,
    DOWNLOAD_TASK,
    REPLAN_START_WITHIN_S,
    REPLAN_TASK,
    START_WITHIN_S,
    UPLOAD_START_WITHIN_S,
    UPLOAD_TASK,
)
from gcs_planner.distributed.vehicle_wire import (
    command_from_json,
    mission_from_json,
    replan_to_json,
)
from gcs_planner.jobs.events import record_event
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.uploads import UploadOutcome, UploadRepository
from gcs_planner.vehicles.commands import CommandReply
from gcs_planner.vehicles.replans import ReplanSpec
from mission.link.commands import IN_PROGRESS_TIMEOUT_S

REPLY_MARGIN_S = 2.0
FIRST_REFRESH_WAIT_S = 2.0  # a replica that has just started: until it has read the states
POLL_FIRST_S = 0.01
POLL_MAX_S = 0.1
BROKER_ERRORS = (OperationalError, redis.RedisError, OSError)
READY = frozenset(("SUCCESS", "FAILURE", "REVOKED"))


class RemoteVehicleOperations:
    def __init__(
        self,
        settings: Settings,
        mirror: MirroredVehicles,
        plans: PlanRepository,
        uploads: UploadRepository,
        hub: EventPublisher,
    ) -> None:
        self.app = make_celery(settings)
        self.mirror, self.plans, self.uploads, self.hub = mirror, plans, uploads, hub
        attempts = settings.command_retries + 1
        self.command_wait_s = (
            START_WITHIN_S + settings.command_timeout_s * attempts + IN_PROGRESS_TIMEOUT_S
            + REPLY_MARGIN_S
        )  # fmt: skip
        self.download_wait_s = (
            START_WITHIN_S + CHECK_LOCK_TIMEOUT_S + max(20.0, 4 * settings.upload_timeout_s)
        )

    def command(self, vehicle: str, action: str, seq: int | None) -> CommandReply:
        self._require_published(vehicle)
        arguments = {"vehicle": vehicle, "action": action, "seq": seq}
        reply = self._call(COMMAND_TASK, vehicle, arguments, START_WITHIN_S, self.command_wait_s)
        return command_from_json(reply)

    def download_mission(self, vehicle: str) -> FlownMission:
        self._require_published(vehicle)
        reply = self._call(
            DOWNLOAD_TASK, vehicle, {"vehicle": vehicle}, START_WITHIN_S, self.download_wait_s
        )
        return mission_from_json(reply)

    def submit_upload(
        self, upload_id: str, vehicle: VehicleConfig, waypoints: str, parts: Mapping[str, str]
    ) -> None:
        arguments = {
            "upload_id": upload_id,
            "vehicle": vehicle.name,
            "waypoints": waypoints,
            "parts": dict(parts),
        }
        try:
            self._require_published(vehicle.name)
            self._send(UPLOAD_TASK, vehicle.name, arguments, UPLOAD_START_WITHIN_S)
        except VehicleOperationError as exc:
            if self.uploads.mark_running(upload_id):
                failed = UploadOutcome(verified=False, timed_out=True, error=exc.detail)
                self.uploads.finish(upload_id, failed)
            if exc.kind == "broker":
                raise

    def submit_replan(self, spec: ReplanSpec) -> None:
        try:
            self._require_published(spec.vehicle)
            arguments = {"job": replan_to_json(spec)}
            self._send(REPLAN_TASK, spec.vehicle, arguments, REPLAN_START_WITHIN_S)
        except VehicleOperationError as exc:
            if self.plans.finish(spec.plan_id, JobStatus.FAILED, error=exc.detail):
                record = self.plans.get(spec.plan_id)
                if record is not None:
                    self.hub.publish(spec.plan_id, record_event(record))
            if exc.kind == "broker":
                raise

    def close(self) -> None:
        self.app.close()

    # -- tasks -------------------------------------------------------------------------------

    def _require_published(self, vehicle: str) -> None:
        self.mirror.wait_refreshed(FIRST_REFRESH_WAIT_S)
        mirrored = self.mirror.get(vehicle)
        if mirrored is None or not mirrored.published:
            detail = mirrored.status().error if mirrored is not None else None
            raise VehicleOperationError(
                "not_open", f"vehicle {vehicle!r}: {detail or 'not configured'}"
            )

    def _send(
        self, task: str, vehicle: str, arguments: dict[str, Any], start_within_s: float
    ) -> Any:
        kwargs = {**arguments, "start_by_s": time.time() + start_within_s}
        try:
            return self.app.send_task(
                task, kwargs=kwargs, queue=self.app.names.vehicle_queue(vehicle)
            )
        except BROKER_ERRORS as exc:
            raise VehicleOperationError("broker", f"the broker cannot be reached: {exc}") from None

    def _call(
        self,
        task: str,
        vehicle: str,
        arguments: dict[str, Any],
        start_within_s: float,
        wait_s: float,
    ) -> dict[str, Any]:
        """Send the task and wait for its reply (polled: one GET per poll, from any thread)."""
        result = self._send(task, vehicle, arguments, start_within_s)
        deadline = time.monotonic() + wait_s
        delay_s = POLL_FIRST_S
        try:
            while True:
                meta = self.app.backend.get_task_meta(result.id)
                if meta.get("status") in READY:
                    result.forget()
                    reply = meta.get("result")
                    if meta.get("status") != "SUCCESS" or not isinstance(reply, dict):
                        detail = f"the vehicles process failed the job: {reply!r}"
                        raise VehicleOperationError("link_failed", detail)
                    return reply
                remaining_s = deadline - time.monotonic()
                if remaining_s <= 0:
                    break
                time.sleep(min(delay_s, remaining_s))
                delay_s = min(delay_s * 2, POLL_MAX_S)
        except BROKER_ERRORS as exc:
            raise VehicleOperationError("broker", f"the broker cannot be reached: {exc}") from None
        raise VehicleOperationError(
            "no_answer",
            f"no answer for vehicle {vehicle!r} from `gcs-planner vehicles` within {wait_s:.0f} s",
        )
