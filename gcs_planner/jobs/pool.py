"""The plan worker pool: spawned worker processes, one job each at a time, and a supervisor thread.

Plans never run in the event loop or a request thread. Each worker has its own pipe and nothing
else is shared, so a worker's death affects only the plan it was running: that plan runs once
more (MAX_ATTEMPTS), then fails. The supervisor thread waits on every pipe and process sentinel,
writes progress to SQLite, publishes it to SSE subscribers, hands queued plans to idle workers
and starts a replacement for each worker that died (with a growing delay if they die starting).
Cancelling a queued plan drops it; cancelling a running one sends `CancelJob` down its pipe.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import threading
import time
from collections import deque
from dataclasses import replace
from multiprocessing.connection import wait
from typing import Any

from gcs_planner.jobs.events import EventHub, plan_event, record_event
from gcs_planner.jobs.messages import (
    CancelJob,
    FromWorker,
    JobCancelled,
    JobDone,
    JobFailed,
    JobProgress,
    JobStarted,
    RunJob,
    WorkerReady,
    WorkerStartFailed,
)
from gcs_planner.jobs.slots import QueuedJob, WorkerSlot, WorkerState
from gcs_planner.jobs.status import FINAL_STATUSES, JobStatus
from gcs_planner.jobs.worker import JobFn, JobOutcome, WorkerConfig
from gcs_planner.storage.plans import PlanRepository

LOG = logging.getLogger(__name__)
SUPERVISOR_POLL_S = 0.2
STOP_TIMEOUT_S = 15.0
CANCELLED_REASON = "cancelled by request"
WORKER_DIED_REASON = "the worker process running this plan died"
MAX_ATTEMPTS = 2  # a plan whose worker died runs once more


class PlanPool:
    """Runs plan jobs in worker processes and keeps the plans table and subscribers informed."""

    def __init__(
        self, plans: PlanRepository, hub: EventHub, job: JobFn, workers: int, niceness: int = 0
    ) -> None:
        self.plans = plans
        self.hub = hub
        self.job = job
        self.workers = workers
        self.niceness = niceness
        self._context = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._queue: deque[QueuedJob] = deque()
        self._slots = [WorkerSlot(index) for index in range(workers)]
        self._stopping = threading.Event()
        self._all_up = threading.Event()
        self._supervisor: threading.Thread | None = None

    # lifecycle -----------------------------------------------------------------------------

    def start(self) -> None:
        # The supervisor starts the workers: their parent-death signal follows the thread that
        # started them, and this one lives exactly as long as the pool.
        self._supervisor = threading.Thread(target=self._supervise, name="plan-pool", daemon=True)
        self._supervisor.start()

    def stop(self) -> None:
        """Stop the workers (running plans are abandoned) and the supervisor. Plans stay queued or
        running in the database: the next start re-queues or fails them."""
        self._stopping.set()
        self._all_up.clear()
        if self._supervisor is not None:
            self._supervisor.join(STOP_TIMEOUT_S)
        with self._lock:
            self._queue.clear()

    @property
    def ready(self) -> bool:
        """Every worker is up and the supervisor runs (False while a dead worker is replaced)."""
        supervising = self._supervisor is not None and self._supervisor.is_alive()
        return supervising and self._all_up.is_set() and not self._stopping.is_set()

    def wait_ready(self, timeout_s: float) -> bool:
        return self._all_up.wait(timeout_s)

    def active_count(self) -> int:
        with self._lock:
            return len(self._queue) + sum(slot.job is not None for slot in self._slots)

    def worker_states(self) -> list[WorkerState]:
        with self._lock:
            return [slot.state() for slot in self._slots]

    # jobs ------------------------------------------------------------------------------------

    def submit(self, plan_id: str, payload: dict[str, Any]) -> None:
        if self._supervisor is None or self._stopping.is_set():
            raise RuntimeError("the plan pool is not running")
        with self._lock:
            self._queue.append(QueuedJob(plan_id, payload, self.job))
            self._dispatch_locked()

    def cancel(self, plan_id: str) -> bool:
        """Ask a queued or running plan to stop; False when this pool does not hold it."""
        with self._lock:
            queued = next((job for job in self._queue if job.plan_id == plan_id), None)
            if queued is not None:
                self._queue.remove(queued)
            running = next((s for s in self._slots if s.job and s.job.plan_id == plan_id), None)
            if running is not None and running.job is not None:
                running.job.cancel_requested = True
                running.send(CancelJob(plan_id))
        if queued is None and running is None:
            return False
        self.plans.request_cancel(plan_id)
        record = self.plans.get(plan_id)
        if record is not None and record.status == JobStatus.QUEUED:
            self._final(plan_id, JobStatus.CANCELLED, error=CANCELLED_REASON)  # not started
        return True

    def _dispatch_locked(self) -> None:
        for slot in self._slots:
            if not self._queue:
                return
            if not slot.idle:
                continue
            job = self._queue.popleft()
            slot.job = job
            if not slot.send(RunJob(job.plan_id, job.payload, job.job)):
                slot.job = None
                self._queue.appendleft(job)

    def _final(
        self,
        plan_id: str,
        status: JobStatus,
        report: dict[str, Any] | None = None,
        error: str | None = None,
        artifacts: dict[str, bytes] | None = None,
    ) -> None:
        self.plans.finish(plan_id, status, report, error, artifacts)
        self._publish_record(plan_id)

    def _publish_record(self, plan_id: str) -> None:
        record = self.plans.get(plan_id)
        if record is not None:
            self.hub.publish(plan_id, record_event(record))

    # the supervisor thread -------------------------------------------------------------------

    def _supervise(self) -> None:
        config = WorkerConfig(
            parent_pid=os.getpid(),
            niceness=self.niceness,
            job_module=getattr(self.job, "__module__", __name__),
        )
        try:
            while not self._stopping.is_set():
                try:
                    self._supervise_once(config)
                except Exception:  # a bug here must not leave the pool without a supervisor
                    LOG.exception("the plan pool supervisor hit an error; it carries on")
                    time.sleep(SUPERVISOR_POLL_S)
        finally:
            with self._lock:
                for slot in self._slots:
                    slot.stop()

    def _supervise_once(self, config: WorkerConfig) -> None:
        self._start_due_workers(config)
        with self._lock:
            conns = {slot.conn: slot for slot in self._slots if slot.conn is not None}
            sentinels = {slot.sentinel: slot for slot in self._slots if slot.sentinel is not None}
        if not conns and not sentinels:
            time.sleep(SUPERVISOR_POLL_S)
            return
        ready = wait([*conns, *sentinels], timeout=SUPERVISOR_POLL_S)
        readable = {conns[item] for item in ready if item in conns}
        ended = {sentinels[item] for item in ready if item in sentinels}
        for slot in self._slots:
            if slot in readable or slot in ended:  # read what a dead worker sent before it died
                for message in slot.receive():
                    self._handle_logged(slot, message)
            if slot in ended:
                self._on_worker_death(slot)

    def _start_due_workers(self, config: WorkerConfig) -> None:
        now_s = time.monotonic()
        for slot in self._slots:
            if slot.running or now_s < slot.start_after_s or self._stopping.is_set():
                continue
            try:
                with self._lock:
                    slot.start(self._context, config)
            except OSError:
                LOG.exception("could not start plan worker %d", slot.index)
                slot.failed_starts += 1
                slot.start_after_s = now_s + slot.next_start_delay_s()

    def _handle_logged(self, slot: WorkerSlot, message: FromWorker) -> None:
        """Handle one message; an error (e.g. a database locked for too long) costs only it."""
        try:
            self._handle(slot, message)
        except Exception:
            LOG.exception("plan worker %d: could not handle %r", slot.index, type(message).__name__)

    def _handle(self, slot: WorkerSlot, message: FromWorker) -> None:
        if isinstance(message, WorkerReady):
            with self._lock:
                slot.ready = True
                self._refresh_all_up_locked()
                self._dispatch_locked()
        elif isinstance(message, WorkerStartFailed):
            LOG.error("plan worker %d could not start: %s", slot.index, message.error)
        elif isinstance(message, JobStarted):
            self._on_started(slot, message.plan_id)
        elif isinstance(message, JobProgress):
            self._on_progress(message)
        else:
            self._on_end(slot, message)

    def _on_started(self, slot: WorkerSlot, plan_id: str) -> None:
        if self.plans.mark_running(plan_id):
            self.hub.publish(plan_id, plan_event(JobStatus.RUNNING))
            return
        with self._lock:  # it was cancelled (or finished) while the job was on its way
            if slot.job is not None and slot.job.plan_id == plan_id:
                slot.send(CancelJob(plan_id))

    def _on_progress(self, message: JobProgress) -> None:
        iteration, of, best_cost = message.iteration, message.of, message.best_cost
        if self.plans.update_progress(message.plan_id, iteration, of, best_cost):
            event = plan_event(
                JobStatus.RUNNING, iteration, of, best_cost, best_path=message.best_path
            )
            self.hub.publish(message.plan_id, event)

    def _on_end(self, slot: WorkerSlot, message: JobDone | JobCancelled | JobFailed) -> None:
        with self._lock:
            job = slot.job
            if job is None or job.plan_id != message.plan_id:
                return
            slot.job = None
            self._dispatch_locked()
        if isinstance(message, JobCancelled) or job.cancel_requested:
            self._final(message.plan_id, JobStatus.CANCELLED, error=CANCELLED_REASON)
        elif isinstance(message, JobFailed):
            LOG.warning("plan %s failed in the worker: %s", message.plan_id, message.error)
            self._final(message.plan_id, JobStatus.FAILED, error=message.error)
        else:
            self._store_outcome(message.plan_id, message.outcome)

    def _store_outcome(self, plan_id: str, outcome: JobOutcome) -> None:
        status = outcome.status if outcome.status in FINAL_STATUSES else JobStatus.FAILED
        if outcome.progress is not None:
            self.plans.update_progress(plan_id, *outcome.progress)
        self._final(plan_id, status, outcome.report, outcome.error, outcome.artifacts)

    def _on_worker_death(self, slot: WorkerSlot) -> None:
        with self._lock:
            job = slot.job
            pid = slot.process.pid if slot.process is not None else None
            exit_code = slot.reap()
            slot.start_after_s = time.monotonic() + slot.next_start_delay_s()
            self._refresh_all_up_locked()
        if self._stopping.is_set():
            return
        LOG.warning("plan worker %d (pid %s) died with exit code %s", slot.index, pid, exit_code)
        if job is not None:
            self._after_worker_death(job)

    def _after_worker_death(self, job: QueuedJob) -> None:
        """The plan of a dead worker runs once more, unless it was cancelled meanwhile."""
        if job.cancel_requested:
            self._final(job.plan_id, JobStatus.CANCELLED, error=CANCELLED_REASON)
        elif job.attempt < MAX_ATTEMPTS and self.plans.requeue(job.plan_id):
            LOG.warning("plan %s runs again after its worker died", job.plan_id)
            self._publish_record(job.plan_id)
            with self._lock:
                self._queue.appendleft(replace(job, attempt=job.attempt + 1))
                self._dispatch_locked()
        else:
            self._final(job.plan_id, JobStatus.FAILED, error=WORKER_DIED_REASON)

    def _refresh_all_up_locked(self) -> None:
        if all(slot.ready for slot in self._slots):
            self._all_up.set()
        else:
            self._all_up.clear()
