"""What a `gcs-planner worker` process holds: its connections, its pool processes' set-up, and the
heartbeat that tells API replicas it is alive.

Connections are opened once per process, on first use (`ProcessResources`): the pool processes
are forked from the main process, and a database or Redis connection must never be shared
across a fork. Each pool process arms the lifeline (it dies with the main process, so `kill -9`
of a worker ends its plans too) and lowers its priority. The main process keeps
`Names.worker_heartbeat(node)` alive with a TTL while it consumes, and lists itself in
`Names.workers`; `live_workers` is what readiness reads.
"""

from __future__ import annotations

import logging
import os
import threading
from dataclasses import dataclass
from typing import Any

import redis

from gcs_planner.core.config import Settings
from gcs_planner.distributed.cluster_metrics import ClusterMetrics, MeteredPlanRunRepository
from gcs_planner.distributed.events import RedisPlanEvents, redis_client
from gcs_planner.distributed.names import Names
from gcs_planner.jobs import lifeline
from gcs_planner.jobs.worker import lower_priority
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRepository

LOG = logging.getLogger(__name__)
MIN_HEARTBEAT_TTL_S = 3.0


@dataclass(frozen=True)
class WorkerResources:
    settings: Settings
    names: Names
    db: Database
    plans: PlanRepository
    runs: MeteredPlanRunRepository
    redis: redis.Redis
    events: RedisPlanEvents
    metrics: ClusterMetrics  # what this process's runs ended as, counted in Redis


class ProcessResources:
    """The resources of the current process, opened on first use (again after a fork)."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self._lock = threading.Lock()
        self._pid: int | None = None
        self._resources: WorkerResources | None = None

    def get(self) -> WorkerResources:
        with self._lock:
            if self._resources is None or self._pid != os.getpid():
                self._resources = self._open()
                self._pid = os.getpid()
            return self._resources

    def _open(self) -> WorkerResources:
        settings = self.settings
        if settings.broker_url is None:
            raise ValueError("scale-out mode needs GCS_PLANNER_BROKER_URL")
        names = Names(settings.redis_prefix)
        db = Database(settings.database)
        client = redis_client(settings.broker_url, "gcs-planner-worker")
        metrics = ClusterMetrics(client, names)
        return WorkerResources(
            settings=settings,
            names=names,
            db=db,
            plans=PlanRepository(db),
            runs=MeteredPlanRunRepository(db, metrics),
            redis=client,
            events=RedisPlanEvents(client, names),
            metrics=metrics,
        )


def start_pool_process(niceness: int) -> None:
    """First thing in each pool process. Celery's prefork pool forks its processes from the
    main process's main thread, which lives as long as the process: the kernel's death signal
    (which follows the forking thread) is safe to arm."""
    lifeline.arm(os.getppid())
    lower_priority(niceness)


def heartbeat_ttl_s(settings: Settings) -> float:
    """A worker silent this long is taken for dead by readiness (as a run's lease)."""
    return max(MIN_HEARTBEAT_TTL_S, settings.plan_lease_s)


class NodeHeartbeat:
    """Keeps `Names.worker_heartbeat(node)` alive with a TTL from a thread of the main process;
    `stop` removes it (a worker that shuts down is not ready any more)."""

    def __init__(self, client: redis.Redis, names: Names, node: str, ttl_s: float) -> None:
        self.client, self.names, self.node, self.ttl_s = client, names, node, ttl_s
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="worker-heartbeat", daemon=True)
        self._thread.start()

    def beat(self) -> None:
        key = self.names.worker_heartbeat(self.node)
        pipe = self.client.pipeline()
        pipe.set(key, os.getpid(), px=int(self.ttl_s * 1000))
        pipe.sadd(self.names.workers, self.node)
        pipe.execute()

    def stop(self) -> None:
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(self.ttl_s)
        try:
            pipe = self.client.pipeline()
            pipe.delete(self.names.worker_heartbeat(self.node))
            pipe.srem(self.names.workers, self.node)
            pipe.execute()
        except redis.RedisError as exc:
            LOG.warning("worker %s: heartbeat not removed: %s", self.node, exc)

    def _run(self) -> None:
        while not self._stopping.is_set():
            try:
                self.beat()
            except redis.RedisError as exc:
                LOG.warning("worker %s: heartbeat failed: %s", self.node, exc)
            self._stopping.wait(self.ttl_s / 3)


def live_workers(client: redis.Redis, names: Names) -> list[str]:
    """The plan worker nodes whose heartbeat is alive; stale members of the set are pruned."""
    members: Any = client.smembers(names.workers)
    nodes = sorted(m.decode() if isinstance(m, bytes) else str(m) for m in members)
    if not nodes:
        return []
    pipe = client.pipeline()
    for node in nodes:
        pipe.exists(names.worker_heartbeat(node))
    alive = [node for node, exists in zip(nodes, pipe.execute(), strict=True) if exists]
    stale = [node for node in nodes if node not in alive]
    if stale:
        client.srem(names.workers, *stale)
    return alive
