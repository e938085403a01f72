"""One run of a plan inside a Celery pool process: claim, run the job, store the final result.

The job runs on the task's thread and touches nothing but memory: a monitor thread does the
I/O. It publishes progress events (at most every `PROGRESS_INTERVAL_S`, as the local workers
send them), writes progress to the database (guarded by the run token), renews the run's lease
every lease/3 and watches for cancellation: the plan's Redis cancel key (every
`CANCEL_POLL_S`) and the database flag (at each renewal, which also covers a Redis that lost
the key). The progress callback raises `PlanCancelled` once cancellation was seen, or once the
run lost its lease to another run: then this run stores nothing. Only the run whose final
result is stored counts it in the cluster metrics (`store_final`).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import redis
from sqlalchemy.exc import SQLAlchemyError

from gcs_planner.api.metrics import algorithm_of
from gcs_planner.distributed.plan_tasks import Limits, claim_plan, record_publisher
from gcs_planner.distributed.worker_process import WorkerResources
from gcs_planner.jobs.events import plan_event
from gcs_planner.jobs.plan_job import build_payload, run_plan_job
from gcs_planner.jobs.pool import CANCELLED_REASON
from gcs_planner.jobs.status import FINAL_STATUSES, JobStatus
from gcs_planner.jobs.worker import PATH_INTERVAL_S, PROGRESS_INTERVAL_S, JobOutcome, PlanCancelled

LOG = logging.getLogger(__name__)
T = TypeVar("T")
MONITOR_TICK_S = 0.05
DB_PROGRESS_INTERVAL_S = 0.25
CANCEL_POLL_S = 0.2
DB_RETRY_S = (0.2, 0.5, 1.0, 2.0, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0)  # a database restart


@dataclass
class _Shared:
    """What the job thread and the monitor share, under `lock`."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    step: tuple[int, int, float] | None = None
    step_published: bool = True
    step_stored: bool = True
    path: list[list[float]] | None = None
    cancelled: bool = False
    lost: bool = False  # another run holds the plan now (or it ended elsewhere)


class RunMonitor:
    def __init__(self, resources: WorkerResources, plan_id: str, token: str) -> None:
        self.resources, self.plan_id, self.token = resources, plan_id, token
        self.shared = _Shared()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"plan-{plan_id}", daemon=True)
        self._next_event_s = self._next_store_s = self._next_cancel_s = 0.0
        self._next_renew_s = time.monotonic() + self._renew_every_s

    @property
    def _renew_every_s(self) -> float:
        return self.resources.settings.plan_lease_s / 3

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stopping.set()
        self._thread.join()

    def _run(self) -> None:
        while not self._stopping.wait(MONITOR_TICK_S):
            now_s = time.monotonic()
            try:
                self._tick(now_s)
            except (redis.RedisError, SQLAlchemyError) as exc:  # a server restarting: go on
                LOG.warning("plan %s: monitor: %s", self.plan_id, exc)
                self._stopping.wait(CANCEL_POLL_S)

    def _tick(self, now_s: float) -> None:
        shared = self.shared
        with shared.lock:
            step, path = shared.step, shared.path
            publish = not shared.step_published and now_s >= self._next_event_s
            store = not shared.step_stored and now_s >= self._next_store_s
            if publish:
                shared.step_published, shared.path = True, None
            if store:
                shared.step_stored = True
        if publish and step is not None:
            self._next_event_s = now_s + PROGRESS_INTERVAL_S
            event = plan_event(JobStatus.RUNNING, *step, best_path=path)
            self.resources.events.publish(self.plan_id, event)
        if store and step is not None:
            self._next_store_s = now_s + DB_PROGRESS_INTERVAL_S
            self.resources.runs.update_progress(self.plan_id, self.token, *step)
        if now_s >= self._next_cancel_s:
            self._next_cancel_s = now_s + CANCEL_POLL_S
            if self.resources.redis.exists(self.resources.names.plan_cancel(self.plan_id)):
                self._set(cancelled=True)
        if now_s >= self._next_renew_s:
            self._next_renew_s = now_s + self._renew_every_s
            lease_s = self.resources.settings.plan_lease_s
            renewal = self.resources.runs.renew_lease(self.plan_id, self.token, lease_s)
            if not renewal.held:
                LOG.warning("plan %s: this run lost its lease; it stops", self.plan_id)
            self._set(cancelled=renewal.cancel_requested, lost=not renewal.held)

    def _set(self, cancelled: bool = False, lost: bool = False) -> None:
        with self.shared.lock:
            self.shared.cancelled |= cancelled
            self.shared.lost |= lost


class RunProgress:
    """The job's progress callback (a `PathProgress`): memory only, the monitor does the rest."""

    def __init__(self, plan_id: str, shared: _Shared) -> None:
        self.plan_id, self.shared = plan_id, shared
        self.last: tuple[int, int, float] | None = None
        self._last_path_s = 0.0

    def __call__(self, iteration: int, of: int, best_cost: float) -> None:
        self.last = (int(iteration), int(of), float(best_cost))
        with self.shared.lock:
            if self.shared.cancelled or self.shared.lost:
                raise PlanCancelled(self.plan_id)
            self.shared.step = self.last
            self.shared.step_published = self.shared.step_stored = False

    def best_path(self, nodes: Any) -> None:
        now_s = time.monotonic()
        if now_s - self._last_path_s >= PATH_INTERVAL_S:
            self._last_path_s = now_s
            path = [[round(float(x), 1), round(float(y), 1)] for x, y, *_ in nodes]
            with self.shared.lock:
                self.shared.path = path


def execute_plan(resources: WorkerResources, plan_id: str, limits: Limits, worker: str) -> str:
    """Claim and run one plan; what became of the message (for the worker's log)."""
    publish_record = record_publisher(resources.plans, resources.events)
    lease_s = resources.settings.plan_lease_s
    token = _retrying(
        plan_id, lambda: claim_plan(resources.runs, publish_record, plan_id, worker, lease_s)
    )
    started_s = time.monotonic()  # the run's start: its duration ends at its final status
    record = resources.plans.get(plan_id) if token is not None else None
    if token is None or record is None:
        return "dropped"
    resources.events.publish(plan_id, plan_event(JobStatus.RUNNING))
    payload = build_payload(
        record.request,
        resources.settings.database,
        max_cells=int(limits["max_cells"]),
        max_threats=int(limits["max_threats"]),
    )
    monitor = RunMonitor(resources, plan_id, token)
    progress = RunProgress(plan_id, monitor.shared)
    monitor.start()
    try:
        outcome = _outcome(plan_id, payload, progress)
    finally:
        monitor.stop()
    if monitor.shared.lost:
        return "superseded"
    if monitor.shared.cancelled:  # as the local pool: a cancel that came late still cancels
        outcome = JobOutcome(status=JobStatus.CANCELLED, error=CANCELLED_REASON)
    run = FinishedRun(plan_id, token, algorithm_of(record.request), started_s)
    if not store_final(resources, run, outcome, progress.last):
        return "superseded"
    publish_record(plan_id)
    return str(outcome.status)


@dataclass(frozen=True)
class FinishedRun:
    plan_id: str
    token: str
    algorithm: str
    started_s: float  # time.monotonic() when this run claimed the plan


def store_final(
    resources: WorkerResources,
    run: FinishedRun,
    outcome: JobOutcome,
    progress: tuple[int, int, float] | None = None,
) -> bool:
    """Store the run's final result, and count it (cluster metrics) only when this run's guarded
    UPDATE stored it: however often the plan was delivered or taken over, it counts once."""
    stored = _retrying(
        run.plan_id,
        lambda: resources.runs.finish_run(
            run.plan_id,
            run.token,
            outcome.status,
            outcome.report,
            outcome.error,
            outcome.artifacts,
            progress=progress,
        ),
    )
    if stored:
        seconds = time.monotonic() - run.started_s
        resources.metrics.record_plan(run.algorithm, outcome.status, seconds)
    return stored


def _outcome(plan_id: str, payload: dict[str, Any], progress: RunProgress) -> JobOutcome:
    try:
        outcome = run_plan_job(payload, progress)
    except PlanCancelled:
        return JobOutcome(status=JobStatus.CANCELLED, error=CANCELLED_REASON)
    except Exception as exc:  # a planner bug fails this plan, not the worker
        LOG.warning("plan %s failed in the worker", plan_id, exc_info=True)
        return JobOutcome(status=JobStatus.FAILED, error=f"{type(exc).__name__}: {exc}")
    if outcome.status not in FINAL_STATUSES:
        return JobOutcome(status=JobStatus.FAILED, error=f"the job ended {outcome.status}")
    return outcome


def _retrying(plan_id: str, unit_of_work: Callable[[], T]) -> T:
    """Run a unit of work on the database, again while the database is away (a restart).
    Raises after the last retry: the task then fails and its message is acknowledged; the sweep
    enqueues the plan again (queued), or once its lease ran out (running)."""
    for delay_s in (*DB_RETRY_S, None):
        try:
            return unit_of_work()
        except SQLAlchemyError as exc:
            if delay_s is None:
                raise
            LOG.warning("plan %s: the database is away (%s); again in %ss", plan_id, exc, delay_s)
            time.sleep(delay_s)
    raise AssertionError("unreachable")
