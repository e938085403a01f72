"""The service's Prometheus metrics (`GET /metrics`), in a registry of the app's own.

Queue depth and vehicle links are read when scraped; plan durations and outcomes are observed by
`MeteredPlanRepository`, upload outcomes by `MeteredUploadRepository`, request latency by the
request gate. `vehicle_link_up` is a gauge other parts may also set (`set_vehicle_link`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from typing import Any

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

PLAN_SECONDS_BUCKETS = (0.5, 1, 2, 5, 10, 30, 60, 120, 300, 600, 1800)
UNKNOWN_ALGORITHM = "unknown"
QUEUE_STATUSES = (JobStatus.QUEUED.value, JobStatus.RUNNING.value)


class ServiceMetrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        self.queue_depth = Gauge(
            "gcs_planner_plan_queue_depth",
            "plans waiting or running",
            ["status"],
            registry=self.registry,
        )
        self.plan_duration = Histogram(
            "gcs_planner_plan_duration_seconds",
            "time from a plan starting to run to its final status",
            ["algorithm"],
            buckets=PLAN_SECONDS_BUCKETS,
            registry=self.registry,
        )
        self.plan_outcomes = Counter(
            "gcs_planner_plan_outcomes",
            "plans finished, by final status",
            ["algorithm", "status"],
            registry=self.registry,
        )
        self.upload_outcomes = Counter(
            "gcs_planner_upload_outcomes",
            "mission uploads finished, by outcome",
            ["vehicle", "outcome"],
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
        self._started: dict[str, tuple[float, str]] = {}
        self._lock = threading.Lock()

    def set_vehicle_link(self, vehicle: str, up: bool) -> None:
        self.vehicle_link_up.labels(vehicle=vehicle).set(1 if up else 0)

    def observe_request(self, method: str, route: str, status_code: int, seconds: float) -> None:
        self.request_latency.labels(method, route, str(status_code)).observe(seconds)

    def plan_started(self, plan_id: str, algorithm: str) -> None:
        with self._lock:
            self._started[plan_id] = (time.monotonic(), algorithm)

    def plan_finished(self, plan_id: str, algorithm: str, status: JobStatus) -> None:
        with self._lock:
            started = self._started.pop(plan_id, None)
        if started is not None:
            self.plan_duration.labels(started[1]).observe(time.monotonic() - started[0])
        self.plan_outcomes.labels(algorithm, status.value).inc()

    def render(self, queue: dict[str, int], links: Iterable[tuple[str, bool]]) -> bytes:
        """The text format, with the queue and link gauges read now."""
        for status, count in queue.items():
            self.queue_depth.labels(status).set(count)
        for vehicle, up in links:
            self.set_vehicle_link(vehicle, up)
        return generate_latest(self.registry)


def _algorithm(request: dict[str, Any]) -> str:
    value = request.get("algorithm")
    return value if isinstance(value, str) and value else UNKNOWN_ALGORITHM


class MeteredPlanRepository(PlanRepository):
    """`PlanRepository` that reports run durations and final statuses to `metrics`."""

    def __init__(self, db: Database, metrics: ServiceMetrics) -> None:
        super().__init__(db)
        self.metrics = metrics

    def mark_running(self, plan_id: str) -> bool:
        changed = super().mark_running(plan_id)
        if changed:
            record = self.get(plan_id)
            algorithm = _algorithm(record.request) if record is not None else UNKNOWN_ALGORITHM
            self.metrics.plan_started(plan_id, algorithm)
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
            record = self.get(plan_id)
            algorithm = _algorithm(record.request) if record is not None else UNKNOWN_ALGORITHM
            self.metrics.plan_finished(plan_id, algorithm, JobStatus(status))
        return changed


class MeteredUploadRepository(UploadRepository):
    """`UploadRepository` that counts upload outcomes in `metrics`."""

    def __init__(self, db: Database, metrics: ServiceMetrics) -> None:
        super().__init__(db)
        self.metrics = metrics

    def finish(self, upload_id: str, outcome: UploadOutcome) -> None:
        super().finish(upload_id, outcome)
        record = self.get(upload_id)
        vehicle = record.vehicle if record is not None else "unknown"
        result = "verified" if outcome.verified else "timed_out" if outcome.timed_out else "failed"
        self.metrics.upload_outcomes.labels(vehicle, result).inc()


router = APIRouter(tags=["metrics"])


@router.get("/metrics", response_class=Response, include_in_schema=False)
def metrics(request: Request) -> Response:
    """The Prometheus text format."""
    service = request.app.state.service
    queue = queue_depths(service.plans, service.pool)  # scale-out: `queued` is the broker's
    links = [(link.name, link.status().open) for link in service.links]
    body = service.metrics.render(queue, links)
    return Response(body, media_type=CONTENT_TYPE_LATEST)
