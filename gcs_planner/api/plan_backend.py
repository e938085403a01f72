"""Where the service's plans run: the local worker pool, or Celery workers (scale-out mode).

Without a broker URL nothing changes: the local `EventHub` and `PlanPool`, and on start the
plans a previous run left are settled (`recover_after_restart`). With `GCS_PLANNER_BROKER_URL`
the hub is the Redis hub and the pool the Celery plan queue (celery and redis are imported only
then); on start nothing is settled, since other replicas and workers are alive: the sweep
re-enqueues what is lost.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from gcs_planner.core.config import Settings
from gcs_planner.jobs.events import EventHub, PlanEventHub
from gcs_planner.jobs.pool import PlanPool
from gcs_planner.jobs.status import JobStatus
from gcs_planner.jobs.worker import JobFn
from gcs_planner.storage.plans import PlanRecord, PlanRepository


class PlanRunner(Protocol):
    """What the service needs of whatever runs its plans (`PlanPool`, `CeleryPlanQueue`)."""

    def start(self) -> None: ...

    def stop(self) -> None: ...

    @property
    def ready(self) -> bool: ...

    def submit(self, plan_id: str, payload: dict[str, Any]) -> None: ...

    def cancel(self, plan_id: str) -> bool: ...

    def active_count(self) -> int: ...


@runtime_checkable
class BrokerQueue(Protocol):
    def broker_queue_length(self) -> int | None: ...


def build_plan_backend(
    settings: Settings, plans: PlanRepository, job: JobFn
) -> tuple[PlanEventHub, PlanRunner]:
    """The event hub and plan runner of this process. In scale-out mode `job` is not used: the
    workers run the plan job (`gcs_planner.jobs.plan_job.run_plan_job`)."""
    if not settings.scale_out or settings.broker_url is None:
        hub = EventHub()
        pool = PlanPool(plans, hub, job, settings.workers, niceness=settings.worker_niceness)
        return hub, pool
    from gcs_planner.distributed.events import RedisEventHub, redis_client
    from gcs_planner.distributed.names import Names
    from gcs_planner.distributed.plan_queue import CeleryPlanQueue

    redis_hub = RedisEventHub(
        redis_client(settings.broker_url, "gcs-planner-api"), Names(settings.redis_prefix)
    )
    return redis_hub, CeleryPlanQueue(settings, plans, redis_hub)


def plans_to_resume(settings: Settings, plans: PlanRepository) -> list[PlanRecord]:
    """On start: the plans a previous run left queued, to queue again (those it left running
    fail); in scale-out mode none (the sweep's work, and they may be running elsewhere)."""
    if settings.scale_out:
        return []
    return plans.recover_after_restart()


def queue_depths(plans: PlanRepository, runner: PlanRunner) -> dict[str, int]:
    """The /metrics queue depth by status; in scale-out mode `queued` is the broker's queue."""
    depths = plans.count_by_status((JobStatus.QUEUED.value, JobStatus.RUNNING.value))
    if isinstance(runner, BrokerQueue):
        length = runner.broker_queue_length()
        if length is not None:  # else the broker does not answer: the database's count
            depths[JobStatus.QUEUED.value] = length
    return depths
