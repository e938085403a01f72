"""The API replica's side of scale-out mode: plans go to Celery workers, events come from Redis.

`CeleryPlanQueue` has the local `PlanPool`'s interface (start, stop, ready, submit, cancel,
active_count), so the service does not know which one it has. It never runs a plan itself: a
plan is a message on the plans queue, which any `gcs-planner worker` takes. Cancelling sets the
plan's database flag and its Redis cancel key, which the worker running it watches; a plan still
queued ends cancelled at once. It also runs this replica's event listener and sweep.
"""

from __future__ import annotations

import logging
from typing import Any

import redis
from kombu.exceptions import KombuError, OperationalError

from gcs_planner.core.config import Settings
from gcs_planner.distributed.celery_app import PlannerCelery, make_celery
from gcs_planner.distributed.cluster_metrics import ClusterMetrics, MeteredPlanRunRepository
from gcs_planner.distributed.events import RedisEventHub, redis_client
from gcs_planner.distributed.plan_tasks import Limits, enqueue_plan, record_publisher
from gcs_planner.distributed.sweep import PlanSweep
from gcs_planner.distributed.worker_process import live_workers
from gcs_planner.jobs.pool import CANCELLED_REASON
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.plans import PlanRepository

LOG = logging.getLogger(__name__)
CANCEL_KEY_TTL_S = 24 * 3600  # longer than any plan runs


def limits_of(settings: Settings) -> Limits:
    return {"max_cells": settings.max_grid_cells, "max_threats": settings.max_threats}


class CeleryPlanQueue:
    def __init__(self, settings: Settings, plans: PlanRepository, hub: RedisEventHub) -> None:
        if settings.broker_url is None:
            raise ValueError("scale-out mode needs GCS_PLANNER_BROKER_URL")
        self.settings, self.plans, self.hub = settings, plans, hub
        self.app: PlannerCelery = make_celery(settings)
        self.names = self.app.names
        self.redis = redis_client(settings.broker_url, "gcs-planner-api")
        # a plan cancelled while queued, or ended by the sweep, counts in the cluster metrics
        self.runs = MeteredPlanRunRepository(plans.db, ClusterMetrics(self.redis, self.names))
        self.sweep = PlanSweep(
            self.runs,
            self.redis,
            self.names,
            enqueue=lambda plan_id: self._enqueue(plan_id, limits_of(settings)),
            publish_record=record_publisher(plans, hub),
            interval_s=settings.sweep_interval_s,
        )
        self._publish_record = record_publisher(plans, hub)

    # lifecycle ---------------------------------------------------------------------------------

    def start(self) -> None:
        self.hub.start()
        self.sweep.start()

    def stop(self) -> None:
        self.sweep.stop()
        self.hub.stop()
        self.app.close()
        self.redis.close()

    @property
    def ready(self) -> bool:
        """The broker answers and at least one plan worker's heartbeat is alive."""
        try:
            return bool(self.redis.ping()) and bool(live_workers(self.redis, self.names))
        except redis.RedisError:
            return False

    def active_count(self) -> int:
        return self.plans.count_active()

    def broker_queue_length(self) -> int | None:
        """Messages waiting in the plans queue (the queue depth of /metrics); None when the
        broker does not answer."""
        try:
            length: Any = self.redis.llen(self.names.broker_key(self.names.plans_queue))
        except redis.RedisError:
            return None
        return int(length)

    # jobs --------------------------------------------------------------------------------------

    def submit(self, plan_id: str, payload: dict[str, Any]) -> None:
        """Send the stored plan to the workers; the message carries its id and limits only
        (the worker reads the request from the database)."""
        limits = payload["limits"]
        self._enqueue(plan_id, {key: int(limits[key]) for key in ("max_cells", "max_threats")})

    def cancel(self, plan_id: str) -> bool:
        """Ask a queued or running plan to stop; False when it is not active."""
        if not self.plans.request_cancel(plan_id):
            return False
        try:
            self.redis.set(self.names.plan_cancel(plan_id), 1, ex=CANCEL_KEY_TTL_S)
        except redis.RedisError as exc:  # the worker also reads the database flag
            LOG.warning("plan %s: cancel key not set: %s", plan_id, exc)
        if self.runs.end_queued(plan_id, JobStatus.CANCELLED, CANCELLED_REASON):
            self._publish_record(plan_id)  # no worker had started it
        return True

    def _enqueue(self, plan_id: str, limits: Limits) -> bool:
        try:
            enqueue_plan(self.app, plan_id, limits)
        except (KombuError, OperationalError, redis.RedisError, OSError) as exc:
            LOG.warning("plan %s not sent to the workers (%s): the sweep sends it", plan_id, exc)
            return False
        return True
