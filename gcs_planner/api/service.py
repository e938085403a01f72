"""The running service: repositories, the plan pool and the upload runner, started and stopped
with the app's lifespan. Routes reach it through `gcs_planner.api.deps`."""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass, field
from typing import Any

from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.jobs.events import EventHub
from gcs_planner.jobs.plan_job import build_payload
from gcs_planner.jobs.pool import PlanPool
from gcs_planner.jobs.uploads import UploadRunner
from gcs_planner.jobs.worker import JobFn
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.storage.uploads import UploadRepository

LOG = logging.getLogger(__name__)


@dataclass
class Service:
    settings: Settings
    job: JobFn
    db: Database = field(init=False)
    plans: PlanRepository = field(init=False)
    terrains: TerrainRepository = field(init=False)
    uploads: UploadRepository = field(init=False)
    hub: EventHub = field(init=False)
    pool: PlanPool = field(init=False)
    uploader: UploadRunner = field(init=False)
    vehicles: dict[str, VehicleConfig] = field(init=False)
    submit_lock: threading.Lock = field(init=False, default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self.db = Database(self.settings.database_path)
        self.plans = PlanRepository(self.db)
        self.terrains = TerrainRepository(self.db)
        self.uploads = UploadRepository(self.db)
        self.hub = EventHub()
        self.pool = PlanPool(
            self.plans,
            self.hub,
            self.job,
            self.settings.workers,
            niceness=self.settings.worker_niceness,
        )
        self.uploader = UploadRunner(
            self.uploads, self.settings.upload_threads, self.settings.upload_timeout_s
        )
        self.vehicles = {vehicle.name: vehicle for vehicle in self.settings.all_vehicles()}

    def start(self) -> None:
        """Open the database, settle what a previous run left unfinished, start the workers."""
        self.db.create_schema()
        requeue = self.plans.recover_after_restart()
        failed_uploads = self.uploads.recover_after_restart()
        self.pool.start()
        for record in requeue:
            self.submit(record.id, record.request)
        if requeue or failed_uploads:
            LOG.info("restart: %d plans re-queued, %d uploads failed", len(requeue), failed_uploads)

    def stop(self) -> None:
        self.pool.stop()
        self.uploader.stop()

    def submit(self, plan_id: str, request: dict[str, Any]) -> None:
        """Queue a stored plan on the worker pool."""
        payload = build_payload(
            request,
            self.settings.database_path,
            max_cells=self.settings.max_grid_cells,
            max_threats=self.settings.max_threats,
        )
        self.pool.submit(plan_id, payload)
