"""The service's Prometheus metrics (`GET /metrics`), in a registry of the app's own.

Queue depth and vehicle links are read when scraped; request latency is observed by the request
gate; plan durations and outcomes by `MeteredPlanRepository`, upload outcomes by
`MeteredUploadRepository`, both reporting to an `OutcomeMeter`. In embedded mode that is
`LocalOutcomes` (counted in this process). In scale-out mode plans and uploads end in other
processes (workers, `gcs-planner vehicles`): every process counts them in Redis
(`gcs_planner.distributed.cluster_metrics`), and a replica's registry holds the collector that
reads those cluster-wide totals at scrape time instead, under the same names.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, Protocol

from fastapi import APIRouter, Request, Response
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)

from gcs_planner.api.plan_backend import queue_depths
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.uploads import UploadOutcome, UploadRepository

if TYPE_CHECKING:
    from gcs_planner.core.config import Settings
    from gcs_planner.distributed.cluster_metrics import ClusterMetrics

PLAN_SECONDS_BUCKETS = (0.5, 1, 2, 5, 10, 30, 60, 120, 300, 600, 1800)
UNKNOWN_ALGORITHM = "unknown"
UNKNOWN_VEHICLE = "unknown"
QUEUE_STATUSES = (JobStatus.QUEUED.value, JobStatus.RUNNING.value)
PLAN_DURATION = "gcs_planner_plan_duration_seconds"
PLAN_DURATION_HELP = "time from a plan starting to run to its final status"
PLAN_OUTCOMES = "gcs_planner_plan_outcomes"
PLAN_OUTCOMES_HELP = "plans finished, by final status"
UPLOAD_OUTCOMES = "gcs_planner_upload_outcomes"
UPLOAD_OUTCOMES_HELP = "mission uploads finished, by outcome"
MAX_TIMED_RUNS = 4096  # starts whose plan never finished here (taken over elsewhere) are dropped


class OutcomeMeter(Protocol):
    """Where plan and upload outcomes are counted (`LocalOutcomes`, `ClusterMetrics`)."""

    def plan_started(self, plan_id: str, algorithm: str) -> None: ...

    def plan_finished(self, plan_id: str, algorithm: str, status: JobStatus) -> None: ...

    def upload_finished(self, vehicle: str, outcome: str) -> None: ...


class RunClock:
    """When each plan running in this process started (monotonic), bounded in size."""

    def __init__(self, capacity: int = MAX_TIMED_RUNS) -> None:
        self.capacity = capacity
        self._started: OrderedDict[str, float] = OrderedDict()
        self._lock = threading.Lock()

    def start(self, plan_id: str) -> None:
        with self._lock:
            self._started[plan_id] = time.monotonic()
            self._started.move_to_end(plan_id)
            while len(self._started) > self.capacity:
                self._started.popitem(last=False)

    def stop(self, plan_id: str) -> float | None:
        """Seconds since the plan's start; None when it did not start in this process."""
        with self._lock:
            started = self._started.pop(plan_id, None)
        return None if started is None else time.monotonic() - started


class LocalOutcomes:
    """Plan durations and outcomes and upload outcomes counted in this process (embedded)."""

    def __init__(self, registry: CollectorRegistry) -> None:
        self.plan_duration = Histogram(
            PLAN_DURATION,
            PLAN_DURATION_HELP,
            ["algorithm"],
            buckets=PLAN_SECONDS_BUCKETS,
            registry=registry,
        )
        self.plan_outcomes = Counter(
            PLAN_OUTCOMES, PLAN_OUTCOMES_HELP, ["algorithm", "status"], registry=registry
        )
        self.upload_outcomes = Counter(
            UPLOAD_OUTCOMES, UPLOAD_OUTCOMES_HELP, ["vehicle", "outcome"], registry=registry
        )
        self.clock = RunClock()

    def plan_started(self, plan_id: str, algorithm: str) -> None:
        self.clock.start(plan_id)

    def plan_finished(self, plan_id: str, algorithm: str, status: JobStatus) -> None:
        seconds = self.clock.stop(plan_id)
        if seconds is not None:
            self.plan_duration.labels(algorithm).observe(seconds)
        self.plan_outcomes.labels(algorithm, status.value).inc()

    def upload_finished(self, vehicle: str, outcome: str) -> None:
        self.upload_outcomes.labels(vehicle, outcome).inc()


class ServiceMetrics:
    """The replica's registry. With `cluster` (scale-out mode) the plan and upload metrics are
    the cluster-wide ones read from Redis; without, they are counted here (`LocalOutcomes`)."""

    def __init__(self, cluster: ClusterMetrics | None = None) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        self.queue_depth = Gauge(
            "gcs_planner_plan_queue_depth",
            "plans waiting or running",
            ["status"],
            registry=self.registry,
        )
        self.vehicle_link_up = Gauge(
            "gcs_planner_vehicle_link_up",
            "1 while the vehicle's link is open, else 0",
            ["vehicle"],
            registry=self.registry,
        )
        self.request_latency = Histogram(
            "gcs_planner_request_duration_seconds",
            "HTTP request latency, by route template",
            ["method", "route", "status_code"],
            registry=self.registry,
        )
        self.outcomes: OutcomeMeter
        self._cluster = cluster
        if cluster is None:
            self.outcomes = LocalOutcomes(self.registry)
        else:
            self.registry.register(cluster.collector())
            self.outcomes = cluster

    def close(self) -> None:
        if self._cluster is not None:
            self._cluster.close()

    def set_vehicle_link(self, vehicle: str, up: bool) -> None:
        self.vehicle_link_up.labels(vehicle=vehicle).set(1 if up else 0)

    def observe_request(self, method: str, route: str, status_code: int, seconds: float) -> None:
        self.request_latency.labels(method, route, str(status_code)).observe(seconds)

    def render(self, queue: dict[str, int], links: Iterable[tuple[str, bool]]) -> bytes:
        """The text format, with the queue and link gauges read now."""
        for status, count in queue.items():
            self.queue_depth.labels(status).set(count)
        for vehicle, up in links:
            self.set_vehicle_link(vehicle, up)
        return generate_latest(self.registry)


def service_metrics(settings: Settings) -> ServiceMetrics:
    """Embedded mode: outcomes counted in this process; scale-out: the cluster's, in Redis
    (redis is imported only then)."""
    if not settings.scale_out or settings.broker_url is None:
        return ServiceMetrics()
    from gcs_planner.distributed.cluster_metrics import cluster_metrics

    return ServiceMetrics(cluster_metrics(settings, "gcs-planner-api-metrics"))


def algorithm_of(request: dict[str, Any]) -> str:
    value = request.get("algorithm")
    return value if isinstance(value, str) and value else UNKNOWN_ALGORITHM


def upload_result(outcome: UploadOutcome) -> str:
    """The `outcome` label of an upload: verified, timed_out or failed."""
    return "verified" if outcome.verified else "timed_out" if outcome.timed_out else "failed"


class MeteredPlanRepository(PlanRepository):
    """`PlanRepository` that reports run durations and final statuses to `meter`."""

    def __init__(self, db: Database, meter: OutcomeMeter) -> None:
        super().__init__(db)
        self.meter = meter

    def mark_running(self, plan_id: str) -> bool:
        changed = super().mark_running(plan_id)
        if changed:
            self.meter.plan_started(plan_id, self._algorithm(plan_id))
        return changed

    def finish(
        self,
        plan_id: str,
        status: JobStatus,
        report: dict[str, Any] | None = None,
        error: str | None = None,
        artifacts: dict[str, bytes] | None = None,
    ) -> bool:
        changed = super().finish(plan_id, status, report, error, artifacts)
        if changed:
            self.meter.plan_finished(plan_id, self._algorithm(plan_id), JobStatus(status))
        return changed

    def _algorithm(self, plan_id: str) -> str:
        record = self.get(plan_id)
        return algorithm_of(record.request) if record is not None else UNKNOWN_ALGORITHM


class MeteredUploadRepository(UploadRepository):
    """`UploadRepository` that counts upload outcomes in `meter`."""

    def __init__(self, db: Database, meter: OutcomeMeter) -> None:
        super().__init__(db)
        self.meter = meter

    def finish(self, upload_id: str, outcome: UploadOutcome) -> None:
        super().finish(upload_id, outcome)
        record = self.get(upload_id)
        vehicle = record.vehicle if record is not None else UNKNOWN_VEHICLE
        self.meter.upload_finished(vehicle, upload_result(outcome))


router = APIRouter(tags=["metrics"])


@router.get("/metrics", response_class=Response, include_in_schema=False)
def metrics(request: Request) -> Response:
    """The Prometheus text format."""
    service = request.app.state.service
    queue = queue_depths(service.plans, service.pool)  # scale-out: `queued` is the broker's
    links = [(link.name, link.status().open) for link in service.links]
    body = service.metrics.render(queue, links)
    return Response(body, media_type=CONTENT_TYPE_LATEST)
