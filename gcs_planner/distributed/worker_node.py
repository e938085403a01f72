"""The main process of `gcs-planner worker`: a Celery prefork worker on the plans queue.

Its node name is unique per process ("gcs-planner-<pid>@<host>"), so several workers may share a
machine; a run's worker is "<node>/<pool process pid>". Gossip, mingle and event heartbeats are
off (the service needs none of them); readiness reads the worker's own heartbeat key instead.
"""

from __future__ import annotations

import os
import socket
from typing import Any

from celery import signals

from gcs_planner.core.config import Settings
from gcs_planner.distributed.celery_app import make_celery
from gcs_planner.distributed.events import redis_client
from gcs_planner.distributed.worker_process import (
    NodeHeartbeat,
    heartbeat_ttl_s,
    start_pool_process,
)


def node_name() -> str:
    return f"gcs-planner-{os.getpid()}@{socket.gethostname()}"


def run_worker(settings: Settings, concurrency: int, queues: list[str], log_level: str) -> int:
    """Run until stopped (SIGTERM: warm shutdown, running plans finish first); the exit code."""
    import gcs_planner.jobs.plan_job  # noqa: F401 - imported once here, the pool processes fork it

    if settings.broker_url is None:
        raise ValueError("scale-out mode needs GCS_PLANNER_BROKER_URL")
    app = make_celery(settings)
    node = node_name()
    client = redis_client(settings.broker_url, "gcs-planner-worker")
    heartbeat = NodeHeartbeat(client, app.names, node, heartbeat_ttl_s(settings))

    def on_pool_process(**_: Any) -> None:
        start_pool_process(settings.worker_niceness)

    def on_ready(**_: Any) -> None:
        heartbeat.start()

    def on_shutting_down(**_: Any) -> None:
        heartbeat.stop()

    signals.worker_process_init.connect(on_pool_process, weak=False, dispatch_uid="gcsp-pool")
    signals.worker_ready.connect(on_ready, weak=False, dispatch_uid="gcsp-ready")
    signals.worker_shutting_down.connect(
        on_shutting_down, weak=False, dispatch_uid="gcsp-shutdown"
    )
    worker = app.Worker(
        hostname=node,
        concurrency=concurrency,
        queues=queues,
        loglevel=log_level.upper(),
        pool="prefork",
        without_gossip=True,
        without_mingle=True,
        without_heartbeat=True,
    )
    worker.start()
    return int(worker.exitcode or 0)
