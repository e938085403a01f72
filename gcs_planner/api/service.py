"""The running service: repositories, the plan pool, the upload runner and the isolated checker,
started and stopped with the app's lifespan; and what the write routes do: admit a plan, cancel
it, store an uploaded terrain. Routes reach it through `gcs_planner.api.deps`.

A plan is admitted (202) only after the checks `gcs-planner plan` makes before planning: the work
limits, then the scenario against its terrain (`PlanningProblem.from_scenario`), run in the
isolated checker so that neither a large terrain nor a slow check touches the API process.
"""

from __future__ import annotations

import logging
import re
import threading
import uuid
from dataclasses import dataclass, field
from typing import Any

from fastapi import HTTPException, status

from gcs_planner.api.checks import Refusal, TerrainSummary, check_scenario, summarize_upload
from gcs_planner.api.errors import FieldError, field_error
from gcs_planner.api.isolation import IsolatedRunner, IsolationBusyError, IsolationError
from gcs_planner.api.limits import plan_request_errors
from gcs_planner.api.metrics import (
    MeteredPlanRepository,
    MeteredUploadRepository,
    ServiceMetrics,
    service_metrics,
)
from gcs_planner.api.models import PlanCreate
from gcs_planner.api.plan_backend import PlanRunner, build_plan_backend, plans_to_resume
from gcs_planner.api.roles import TokenBook
from gcs_planner.api.vehicle_backend import (
    VehicleOperations,
    VehicleRegistry,
    build_vehicle_backend,
    settle_uploads,
)
from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.jobs.events import PlanEventHub, record_event
from gcs_planner.jobs.plan_job import build_payload
from gcs_planner.jobs.status import JobStatus
from gcs_planner.jobs.uploads import UploadRunner
from gcs_planner.jobs.worker import JobFn
from gcs_planner.storage.audit import AuditRepository
from gcs_planner.storage.db import Database, utc_now_iso
from gcs_planner.storage.plans import PlanRecord, PlanRepository
from gcs_planner.storage.terrains import TerrainRecord, TerrainRepository
from gcs_planner.storage.uploads import UploadRepository
from gcs_planner.vehicles.replans import ReplanRunner

LOG = logging.getLogger(__name__)
CHECKER_BASE_BYTES = 512 << 20  # the helper's interpreter, numpy and tifffile, with room
CHECKER_BYTES_PER_CELL = 64  # float64 grid and the decoder's temporaries
CHECKER_TIMEOUT_S = 30.0
CANCELLED_REASON = "cancelled by request"
RETRY_AFTER_S = "5"
_FIELD_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


@dataclass
class Service:
    settings: Settings
    job: JobFn
    db: Database = field(init=False)
    metrics: ServiceMetrics = field(init=False)
    audit: AuditRepository = field(init=False)
    tokens: TokenBook = field(init=False)
    plans: PlanRepository = field(init=False)
    terrains: TerrainRepository = field(init=False)
    uploads: UploadRepository = field(init=False)
    hub: PlanEventHub = field(init=False)  # local, or Redis in scale-out mode (plan_backend)
    pool: PlanRunner = field(init=False)  # the local pool, or the Celery plan queue
    uploader: UploadRunner = field(init=False)
    vehicles: dict[str, VehicleConfig] = field(init=False)
    links: VehicleRegistry = field(init=False)  # one live link per vehicle, or their mirror
    operations: VehicleOperations = field(init=False)  # commands, mission reads, uploads, re-plans
    checker: IsolatedRunner = field(init=False)
    replans: ReplanRunner = field(init=False)  # re-plans of flying vehicles, in threads
    submit_lock: threading.Lock = field(init=False, default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self.db = Database(self.settings.database)
        self.metrics = service_metrics(self.settings)  # scale-out: the cluster's, from Redis
        self.tokens = TokenBook(self.settings)
        self.plans = MeteredPlanRepository(self.db, self.metrics.outcomes)
        self.terrains = TerrainRepository(self.db)
        self.uploads = MeteredUploadRepository(self.db, self.metrics.outcomes)
        self.audit = AuditRepository(self.db)
        self.hub, self.pool = build_plan_backend(self.settings, self.plans, self.job)
        self.vehicles = {vehicle.name: vehicle for vehicle in self.settings.all_vehicles()}
        backend = build_vehicle_backend(  # scale-out: a mirror of `gcs-planner vehicles`
            self.settings,
            list(self.vehicles.values()),
            self.plans,
            self.uploads,
            self.terrains,
            self.hub,
        )
        self.links, self.uploader = backend.links, backend.uploader
        self.replans, self.operations = backend.replans, backend.operations
        memory_bytes = (
            CHECKER_BASE_BYTES
            + CHECKER_BYTES_PER_CELL * self.settings.max_grid_cells
            + 2 * self.settings.max_upload_bytes  # the file, and its copy through the pipe
        )
        self.checker = IsolatedRunner(memory_bytes, CHECKER_TIMEOUT_S)

    def start(self) -> None:
        """Open the database, settle what a previous run left unfinished, start the workers."""
        self.db.create_schema()
        self.links.start()
        requeue = self.replans.settle_after_restart(plans_to_resume(self.settings, self.plans))
        failed_uploads = settle_uploads(self.settings, self.uploads)
        self.pool.start()
        self.checker.start()
        for record in requeue:
            self.submit(record.id, record.request)
        if requeue or failed_uploads:
            LOG.info("restart: %d plans re-queued, %d uploads failed", len(requeue), failed_uploads)

    def stop(self) -> None:
        self.pool.stop()
        self.uploader.stop()
        self.replans.stop()
        self.links.stop()
        self.operations.close()
        self.checker.stop()
        self.metrics.close()

    # plans -------------------------------------------------------------------------------------

    def admit_plan(self, body: PlanCreate) -> str:
        """Check, store and queue a plan request; its id. Raises `FieldError` (422) for what
        `gcs-planner plan` would refuse, HTTP 429 when `max_concurrent_jobs` plans are active."""
        errors = plan_request_errors(body, self.settings, self.terrains)
        if errors:
            raise FieldError(errors)
        self._refuse_when_full()  # before the check: a full service does no work for a request
        request = body.model_dump(mode="json")
        refusal = self._check(request["scenario"])
        if refusal is not None:
            loc = ("body", "scenario", *_field_parts(refusal.field))
            raise FieldError([field_error(loc, refusal.reason, refusal.status)])
        with self.submit_lock:
            self._refuse_when_full()
            plan_id = uuid.uuid4().hex
            self.plans.create(plan_id, request)
            self.submit(plan_id, request)
        return plan_id

    def cancel_plan(self, record: PlanRecord) -> JobStatus:
        """Cancel a queued or running plan (409 when it has finished); its status now."""
        if record.finished:
            raise HTTPException(
                status.HTTP_409_CONFLICT, f"plan {record.id} is already {record.status}"
            )
        if not self.pool.cancel(record.id):  # not in this pool (e.g. left from a previous run)
            self.plans.request_cancel(record.id)
            self.plans.finish(record.id, JobStatus.CANCELLED, error=CANCELLED_REASON)
            finished = self.plans.get(record.id)
            if finished is not None:
                self.hub.publish(record.id, record_event(finished))
        current = self.plans.get(record.id)
        return JobStatus(current.status if current is not None else record.status)

    def _refuse_when_full(self) -> None:
        limit = self.settings.max_concurrent_jobs
        if self.plans.count_active() >= limit:
            raise HTTPException(
                status.HTTP_429_TOO_MANY_REQUESTS,
                f"{limit} plans are queued or running, the limit max_concurrent_jobs={limit}",
                headers={"Retry-After": RETRY_AFTER_S},
            )

    def _check(self, scenario: dict[str, Any]) -> Refusal | None:
        settings = self.settings
        try:
            return self.checker.call(
                check_scenario,
                scenario,
                settings.database,
                settings.max_grid_cells,
                settings.max_threats,
            )
        except IsolationBusyError as exc:
            raise _busy(exc) from None
        except IsolationError as exc:
            return Refusal("scenario", f"cannot be checked: {exc.reason}")

    # terrains ----------------------------------------------------------------------------------

    def store_terrain(self, data: bytes, filename: str, cell_size_m: float | None) -> TerrainRecord:
        """Decode an uploaded DEM in the isolated checker and store it with its summary.
        Raises `FieldError` for a file that cannot be used, HTTP 413 for one over a limit."""
        max_cells = self.settings.max_grid_cells
        try:
            result = self.checker.call(summarize_upload, data, filename, cell_size_m, max_cells)
        except IsolationBusyError as exc:
            raise _busy(exc) from None
        except IsolationError as exc:
            reason = f"the file cannot be decoded within the service's limits: it {exc.reason}"
            raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE, reason) from None
        if isinstance(result, Refusal):
            if result.cells is not None:
                raise _too_many_cells(result.cells, max_cells)
            location = "cell_size_m" if "cell_size" in f"{result.field} {result.reason}" else "file"
            raise FieldError([field_error(("body", location), result.reason)])
        summary: TerrainSummary = result
        cells = summary.rows * summary.cols
        if summary.no_data_cells:
            reason = f"{summary.no_data_cells} of {cells} cells are no-data or not finite"
            raise FieldError([field_error(("body", "file"), reason)])
        if cells > max_cells:
            raise _too_many_cells(cells, max_cells)
        record = TerrainRecord(
            id=uuid.uuid4().hex,
            created_at=utc_now_iso(),
            filename=filename,
            cell_size_m=cell_size_m,
            rows=summary.rows,
            cols=summary.cols,
            cell_x_m=summary.cell_x_m,
            cell_y_m=summary.cell_y_m,
            min_m=summary.min_m,
            max_m=summary.max_m,
        )
        self.terrains.create(record, data)
        return record

    def submit(self, plan_id: str, request: dict[str, Any]) -> None:
        """Queue a stored plan on the worker pool."""
        payload = build_payload(
            request,
            self.settings.database,
            max_cells=self.settings.max_grid_cells,
            max_threats=self.settings.max_threats,
        )
        self.pool.submit(plan_id, payload)


def _field_parts(field_path: str) -> list[str | int]:
    """ "threats[2].radius_m" -> ["threats", 2, "radius_m"]"""
    return [int(index) if index else name for name, index in _FIELD_PART.findall(field_path)]


def _too_many_cells(cells: int, max_cells: int) -> HTTPException:
    return HTTPException(
        status.HTTP_413_CONTENT_TOO_LARGE,
        f"the grid has {cells} cells, over the limit max_grid_cells={max_cells}",
    )


def _busy(exc: IsolationError) -> HTTPException:
    return HTTPException(
        status.HTTP_503_SERVICE_UNAVAILABLE,
        f"{exc.reason}; retry shortly",
        headers={"Retry-After": RETRY_AFTER_S},
    )
