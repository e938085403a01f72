"""The plan task (scale-out mode): a Celery task that runs one plan, idempotent by plan id.

A message carries only the plan's id and the limits it was admitted under; the worker reads the
request from the database and runs the same job as the local pool (`run_plan_job` on
`build_payload`). Before running, the worker claims the plan (`claim_plan`): a message for a
plan already final, or running under the live lease of another run, is acknowledged and
dropped; a plan whose run is dead (its lease ran out, or its pool process on this machine is
gone, as after `reject_on_worker_lost` re-delivered the message) is taken over, unless it has
run `MAX_ATTEMPTS` times already, when it fails as a plan of the local pool would.
"""

from __future__ import annotations

import logging
import os
import socket
import time
import uuid
from collections.abc import Callable
from typing import Any

from gcs_planner.distributed.celery_app import PlannerCelery
from gcs_planner.distributed.events import RedisPlanEvents
from gcs_planner.distributed.worker_process import ProcessResources
from gcs_planner.jobs.events import record_event
from gcs_planner.jobs.pool import CANCELLED_REASON, MAX_ATTEMPTS, WORKER_DIED_REASON
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.plan_runs import PlanRunRepository, RunState
from gcs_planner.storage.plans import PLAN_KIND, PlanRepository

LOG = logging.getLogger(__name__)
PLAN_TASK = "gcs_planner.plan"
CLAIM_ROUNDS = 3  # decisions made again when another process changed the plan meanwhile

Limits = dict[str, int]


def register(app: PlannerCelery) -> None:
    resources = ProcessResources(app.settings)  # opened in each worker process on first use

    @app.task(  # type: ignore[untyped-decorator]  # celery ships no type hints
        name=PLAN_TASK,
        bind=True,
        ignore_result=True,
        acks_late=True,
        reject_on_worker_lost=True,
    )
    def run_plan(task: Any, plan_id: str, limits: Limits) -> str:
        # The planner's imports only where plans run (an API replica registers this too).
        from gcs_planner.distributed.worker_run import execute_plan

        worker = f"{task.request.hostname}/{os.getpid()}"
        return execute_plan(resources.get(), plan_id, limits, worker)


def enqueue_plan(app: PlannerCelery, plan_id: str, limits: Limits) -> None:
    """Send a plan's message to the plans queue (each message of a plan has its own task id)."""
    app.send_task(
        PLAN_TASK,
        args=[plan_id, limits],
        task_id=f"{plan_id}.{uuid.uuid4().hex[:12]}",
        queue=app.names.plans_queue,
        ignore_result=True,  # the result is in the database: no result subscription here
    )


def plan_id_of_task(task_id: str) -> str:
    """The plan a message is for, from its task id (`enqueue_plan`)."""
    return task_id.partition(".")[0]


def worker_host(worker: str) -> str:
    """The machine of a run's worker "<name>@<host>/<pid>"."""
    node = worker.rpartition("/")[0]
    return node.rpartition("@")[2]


def holder_gone(worker: str | None) -> bool:
    """True when the process holding a run is on this machine and no longer exists (a pool
    process killed under a live main worker process): its lease need not be waited out."""
    if worker is None:
        return True
    pid_text = worker.rpartition("/")[2]
    if worker_host(worker) != socket.gethostname() or not pid_text.isdigit():
        return False
    try:
        os.kill(int(pid_text), 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def claim_plan(
    runs: PlanRunRepository,
    publish_record: Callable[[str], None],
    plan_id: str,
    worker: str,
    lease_s: float,
) -> str | None:
    """This run's token when the plan is now this run's to plan; None when the message is to be
    dropped (the plan is final, runs elsewhere, or was ended here: cancelled or failed)."""
    for _ in range(CLAIM_ROUNDS):
        state = runs.state(plan_id)
        if state is None or state.status.finished or state.kind != PLAN_KIND:
            why = "unknown" if state is None else f"{state.kind}, {state.status}"
            LOG.info("plan %s: dropped (%s)", plan_id, why)  # a re-plan is not ours to run
            return None
        running = state.status == JobStatus.RUNNING
        if running and state.lease_live(time.time()) and not holder_gone(state.worker):
            LOG.info("plan %s: dropped (running on %s)", plan_id, state.worker)
            return None
        ending = _ending(state)
        if ending is not None:
            if runs.end_unstarted(state, *ending):
                publish_record(plan_id)
                return None
            continue
        token = uuid.uuid4().hex
        if runs.start_run(state, token, worker, lease_s):
            return token
    LOG.warning("plan %s: not claimed, it kept changing; the sweep enqueues it again", plan_id)
    return None


def _ending(state: RunState) -> tuple[JobStatus, str] | None:
    """How a plan that no live run holds ends instead of running (None: it runs)."""
    if state.cancel_requested:
        return JobStatus.CANCELLED, CANCELLED_REASON
    if state.status == JobStatus.RUNNING and state.attempts >= MAX_ATTEMPTS:
        return JobStatus.FAILED, WORKER_DIED_REASON
    return None


def record_publisher(
    plans: PlanRepository, events: RedisPlanEvents
) -> Callable[[str], None]:
    """Publishes the event of a plan's stored state."""

    def publish(plan_id: str) -> None:
        record = plans.get(plan_id)
        if record is not None:
            events.publish(plan_id, record_event(record))

    return publish

