"""The `gcs-planner vehicles` process: the one owner of the configured vehicles' links in
scale-out mode.

It opens the `VehicleLinks`, runs the `UploadRunner` and `ReplanRunner` on them (they write the
database as in embedded mode; re-plan events go to Redis for every API replica), publishes each
vehicle's state (`StatePublisher`), and consumes the vehicles' Celery queues with a worker in
its main thread (the thread pool: jobs of different vehicles run side by side, those of one
vehicle one at a time, `VehicleJobs`). SIGTERM or SIGINT stops the worker warmly; then the
links close and the state keys are withdrawn, so the API shows the links down at once.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import uuid
from typing import Any

from gcs_planner.api.metrics import MeteredPlanRepository, MeteredUploadRepository
from gcs_planner.api.vehicle_backend import LocalVehicleOperations, RelayHub
from gcs_planner.core.config import Settings
from gcs_planner.distributed.celery_app import make_celery
from gcs_planner.distributed.cluster_metrics import ClusterMetrics
from gcs_planner.distributed.events import RedisPlanEvents, redis_client
from gcs_planner.distributed.names import Names
from gcs_planner.distributed.vehicle_publisher import (
    OWNER_TTL_S,
    StatePublisher,
    claim_vehicles,
    release_vehicles,
)
from gcs_planner.distributed.vehicle_settle import fail_lost_jobs, settle_interrupted
from gcs_planner.distributed.vehicle_tasks import (
    REPLAN_START_WITHIN_S,
    UPLOAD_START_WITHIN_S,
    VehicleJobs,
    attach_jobs,
)
from gcs_planner.jobs.uploads import UploadRunner
from gcs_planner.replan.policy import InfeasiblePolicy
from gcs_planner.storage.db import Database
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.vehicles.links import LinkOptions, VehicleLinks
from gcs_planner.vehicles.replans import ReplanRunner

LOG = logging.getLogger(__name__)
THREADS_PER_VEHICLE = 2  # a job under way and the next one, taken off the queue


class VehiclesProcess:
    def __init__(self, settings: Settings, log_level: str = "info") -> None:
        if settings.broker_url is None:
            raise ValueError("gcs-planner vehicles needs GCS_PLANNER_BROKER_URL")
        self.settings, self.log_level = settings, log_level
        self.vehicles = settings.all_vehicles()
        self.names = Names(settings.redis_prefix)
        self.owner = f"{socket.gethostname()}/{os.getpid()}/{uuid.uuid4().hex[:8]}"
        self.redis = redis_client(settings.broker_url)
        self.db = Database(settings.database)
        self.metrics = ClusterMetrics(self.redis, self.names)  # re-plans and uploads end here
        self.plans = MeteredPlanRepository(self.db, self.metrics)
        self.uploads = MeteredUploadRepository(self.db, self.metrics)
        hub = RelayHub(RedisPlanEvents(self.redis, self.names))
        self.links = VehicleLinks(self.vehicles, LinkOptions.from_settings(settings))
        uploader = UploadRunner(
            self.uploads,
            settings.upload_threads,
            settings.upload_timeout_s,
            clients=self.links.mission_client,
        )
        replans = ReplanRunner(
            self.plans,
            self.uploads,
            TerrainRepository(self.db),
            hub,
            InfeasiblePolicy(settings.replan_on_infeasible),
        )
        self.operations = LocalVehicleOperations(self.links, uploader, replans)
        self.jobs = VehicleJobs(self.operations, self.plans, self.uploads, hub)
        self.publisher = StatePublisher(list(self.links), self.redis, self.names, self.owner)
        self._stop_sweeps = threading.Event()
        self._sweeper = threading.Thread(target=self._sweep, name="vehicle-sweep", daemon=True)

    @property
    def vehicle_names(self) -> list[str]:
        return [vehicle.name for vehicle in self.vehicles]

    def run(self) -> int:
        """Claim the vehicles, run until SIGTERM/SIGINT; the worker's exit code. Raises
        `OwnedElsewhereError` when another vehicles process runs one of them."""
        claim_vehicles(self.redis, self.names, self.vehicle_names, self.owner, OWNER_TTL_S + 1.0)
        try:
            self.db.create_schema()
            failed = settle_interrupted(self.db, self.vehicle_names)
            if any(failed):
                LOG.info("start: %d uploads and %d re-plans were interrupted", *failed)
            self.links.start()
            self.publisher.start()
            self._sweeper.start()
            return self._work()
        finally:
            self._stop_sweeps.set()
            self.operations.uploader.stop()
            self.operations.replans.stop()
            self.links.stop()
            self.publisher.stop()
            release_vehicles(self.redis, self.names, self.vehicle_names, self.owner)
            self.db.dispose()

    def _work(self) -> int:
        app = make_celery(self.settings)
        attach_jobs(app, self.jobs)
        worker: Any = app.Worker(
            hostname=f"vehicles-{os.getpid()}@{socket.gethostname()}",
            pool_cls="threads",
            concurrency=THREADS_PER_VEHICLE * max(len(self.vehicles), 1),
            queues=[self.names.vehicle_queue(name) for name in self.vehicle_names],
            loglevel=self.log_level.upper(),
            quiet=True,
            without_mingle=True,
            without_gossip=True,
        )
        print(
            f"gcs-planner: vehicles {', '.join(self.vehicle_names)} run here ({self.owner})",
            flush=True,
        )
        worker.start()
        exit_code = getattr(worker, "exitcode", 0)
        return int(exit_code) if isinstance(exit_code, int) else 0

    def _sweep(self) -> None:
        interval_s = self.settings.sweep_interval_s
        while not self._stop_sweeps.wait(interval_s):
            try:
                fail_lost_jobs(
                    self.db, self.vehicle_names, UPLOAD_START_WITHIN_S, REPLAN_START_WITHIN_S
                )
            except Exception:  # the sweep must outlive a database restart
                LOG.exception("vehicle sweep failed; it runs again in %s s", interval_s)
