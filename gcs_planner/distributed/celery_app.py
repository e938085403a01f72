"""The Celery app of scale-out mode, built from the service's settings (no module-level app).

Plans go to the deployment's plans queue (`gcs-planner worker`), vehicle jobs to one queue per
vehicle (`gcs-planner vehicles`). A task's message is acknowledged only after the task ends
(`acks_late`), and a worker process that dies mid-task hands its message back to the broker
(`reject_on_worker_lost`), so another worker runs it; every key the broker and the result
backend write carries the deployment's prefix.
"""

from __future__ import annotations

from typing import Any

from celery import Celery

from gcs_planner.core.config import Settings
from gcs_planner.distributed.names import Names

RESULT_EXPIRES_S = 600  # replies of vehicle jobs; plan results live in the database
VISIBILITY_TIMEOUT_S = 3600  # an unacknowledged message returns to the queue after this


class PlannerCelery(Celery):  # type: ignore[misc]  # celery ships no type hints
    """A Celery app that carries the settings it was built from (tasks read them)."""

    settings: Settings
    names: Names


def make_celery(settings: Settings) -> PlannerCelery:
    if settings.broker_url is None:
        raise ValueError("scale-out mode needs GCS_PLANNER_BROKER_URL (redis://host:6379/0)")
    names = Names(settings.redis_prefix)
    app = PlannerCelery("gcs_planner", set_as_current=False)
    transport: dict[str, Any] = {
        "visibility_timeout": VISIBILITY_TIMEOUT_S,
        "global_keyprefix": f"{settings.redis_prefix}:celery:",
    }
    app.conf.update(
        broker_url=settings.broker_url,
        result_backend=settings.broker_url,
        broker_transport_options=transport,
        result_backend_transport_options={"global_keyprefix": f"{settings.redis_prefix}:celery:"},
        result_expires=RESULT_EXPIRES_S,
        task_serializer="json",
        result_serializer="json",
        accept_content=["json"],
        task_default_queue=names.plans_queue,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        broker_connection_retry_on_startup=True,
        worker_hijack_root_logger=False,
        enable_utc=True,
    )
    app.settings = settings
    app.names = names
    _register_tasks(app)
    return app


def _register_tasks(app: PlannerCelery) -> None:
    """Each task module registers its tasks on the app (`register(app)`)."""
    # The task modules import this one: they are imported here, not at the top.
    from gcs_planner.distributed import plan_tasks, vehicle_tasks

    plan_tasks.register(app)
    vehicle_tasks.register(app)
