"""The plan worker pool: a spawn-context ProcessPoolExecutor, a progress pump thread, cancellation.

Plans never run in the event loop or a request thread. Workers report through a manager queue;
the pump thread writes progress to SQLite and publishes it to SSE subscribers. Cancelling a queued
plan drops its future; cancelling a running one sets its manager event, which the worker's progress
callback turns into `PlanCancelled`.
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import queue
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import partial
from multiprocessing.managers import SyncManager
from typing import Any

from gcs_planner.jobs.events import EventHub
from gcs_planner.jobs.worker import (
    JobFn,
    JobOutcome,
    PlanCancelled,
    lower_priority,
    run_job,
    warm_up,
)
from gcs_planner.storage.plans import CANCELLED, FAILED, FINAL_STATUSES, QUEUED, PlanRepository

LOG = logging.getLogger(__name__)
PUMP_POLL_S = 0.2
WARM_UP_TIMEOUT_S = 120.0
CANCELLED_REASON = "cancelled by request"
WORKER_DIED_REASON = "the worker process running this plan died"
MAX_ATTEMPTS = 2  # a plan whose pool broke before it started runs once more


@dataclass
class _Job:
    future: Future[JobOutcome]
    cancel: Any  # a manager Event proxy
    payload: dict[str, Any]
    job: JobFn
    attempt: int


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
        self._jobs: dict[str, _Job] = {}
        self._stopping = threading.Event()
        self._ready = threading.Event()
        self._manager: SyncManager | None = None
        self._executor: ProcessPoolExecutor | None = None
        self._events: Any = None
        self._pump: threading.Thread | None = None

    # lifecycle -----------------------------------------------------------------------------

    def start(self) -> None:
        self._manager = self._context.Manager()
        self._events = self._manager.Queue()
        self._executor = self._new_executor()
        self._pump = threading.Thread(target=self._pump_events, name="plan-progress", daemon=True)
        self._pump.start()
        threading.Thread(target=self._warm_up, name="plan-warm-up", daemon=True).start()

    def stop(self) -> None:
        """Cancel what is queued, stop the workers (running plans are abandoned) and the pump."""
        self._stopping.set()
        self._ready.clear()
        with self._lock:
            jobs = list(self._jobs.values())
            executor, self._executor = self._executor, None
        for job in jobs:
            job.future.cancel()
        if executor is not None:
            for process in list(getattr(executor, "_processes", {}).values()):
                process.terminate()
            executor.shutdown(wait=True, cancel_futures=True)
        if self._pump is not None:
            self._pump.join(timeout=5.0)
        if self._manager is not None:
            self._manager.shutdown()
            self._manager = None

    @property
    def ready(self) -> bool:
        return self._ready.is_set() and not self._stopping.is_set()

    def wait_ready(self, timeout_s: float) -> bool:
        return self._ready.wait(timeout_s)

    def active_count(self) -> int:
        with self._lock:
            return len(self._jobs)

    # jobs ------------------------------------------------------------------------------------

    def submit(self, plan_id: str, payload: dict[str, Any]) -> None:
        self._submit(plan_id, payload, self.job, attempt=1)

    def _submit(self, plan_id: str, payload: dict[str, Any], job: JobFn, attempt: int) -> None:
        with self._lock:
            if self._executor is None or self._manager is None:
                raise RuntimeError("the plan pool is not running")
            cancel = self._manager.Event()
            task = partial(run_job, job, plan_id, payload, self._events, cancel)
            try:
                future = self._executor.submit(task)
            except BrokenProcessPool:  # a worker died and the pool was not replaced yet
                self._executor = self._new_executor()
                future = self._executor.submit(task)
            self._jobs[plan_id] = _Job(future, cancel, payload, job, attempt)
        future.add_done_callback(partial(self._finished, plan_id))

    def cancel(self, plan_id: str) -> bool:
        """Ask a queued or running plan to stop; False when this pool does not hold it."""
        with self._lock:
            job = self._jobs.get(plan_id)
        if job is None:
            return False
        self.plans.request_cancel(plan_id)
        job.cancel.set()
        job.future.cancel()  # succeeds only while it waits in the executor's own queue
        record = self.plans.get(plan_id)
        if record is not None and record.status == QUEUED:
            # Not started: final now. The worker that reaches it sees the flag and skips it.
            self._final(plan_id, CANCELLED, error=CANCELLED_REASON)
        return True

    def _finished(self, plan_id: str, future: Future[JobOutcome]) -> None:
        with self._lock:
            job = self._jobs.get(plan_id)
            if job is not None and job.future is future:
                del self._jobs[plan_id]
        if self._stopping.is_set():
            return  # the plan stays `running` in the DB; the next start marks it interrupted
        if future.cancelled():
            self._final(plan_id, CANCELLED, error=CANCELLED_REASON)
            return
        error = future.exception()
        if isinstance(error, PlanCancelled):
            self._final(plan_id, CANCELLED, error=CANCELLED_REASON)
        elif isinstance(error, BrokenProcessPool):
            self._replace_broken_executor()
            self._after_broken_pool(plan_id, job)
        elif error is not None:
            LOG.warning("plan %s failed in the worker: %r", plan_id, error)
            self._final(plan_id, FAILED, error=f"{type(error).__name__}: {error}")
        else:
            outcome = future.result()
            status = outcome.status if outcome.status in FINAL_STATUSES else FAILED
            if outcome.progress is not None:
                self.plans.update_progress(plan_id, *outcome.progress)
            self._final(plan_id, status, outcome.report, outcome.error, outcome.artifacts)

    def _after_broken_pool(self, plan_id: str, job: _Job | None) -> None:
        """A dead worker breaks the whole executor: plans that had not started run again (once);
        the plan that was running when the worker died fails."""
        record = self.plans.get(plan_id)
        retry = (
            job is not None
            and job.attempt < MAX_ATTEMPTS
            and not job.cancel.is_set()
            and record is not None
            and record.status == QUEUED
        )
        if retry and job is not None:
            self._submit(plan_id, job.payload, job.job, attempt=job.attempt + 1)
        else:
            self._final(plan_id, FAILED, error=WORKER_DIED_REASON)

    def _final(
        self,
        plan_id: str,
        status: str,
        report: dict[str, Any] | None = None,
        error: str | None = None,
        artifacts: dict[str, bytes] | None = None,
    ) -> None:
        self.plans.finish(plan_id, status, report, error, artifacts)
        record = self.plans.get(plan_id)
        if record is not None:
            event = {
                "status": record.status,
                "iteration": record.progress_iteration,
                "of": record.progress_of,
                "best_cost": record.progress_best_cost,
                "error": record.error,
            }
            self.hub.publish(plan_id, event)

    # worker processes ------------------------------------------------------------------------

    def _new_executor(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=self._context,
            initializer=lower_priority,
            initargs=(self.niceness,),
        )

    def _replace_broken_executor(self) -> None:
        with self._lock:
            if self._stopping.is_set() or self._executor is None:
                return
            broken = self._executor
            if not getattr(broken, "_broken", False):
                return
            self._executor = self._new_executor()
        broken.shutdown(wait=False, cancel_futures=True)
        LOG.warning("a plan worker died; the pool was restarted")

    def _warm_up(self) -> None:
        with self._lock:
            executor = self._executor
        if executor is None:
            return
        module = getattr(self.job, "__module__", __name__)
        futures = [executor.submit(warm_up, module) for _ in range(self.workers)]
        try:
            for future in futures:
                future.result(timeout=WARM_UP_TIMEOUT_S)
        except Exception as exc:  # noqa: BLE001 - readiness reports it; the pool stays not ready
            if not self._stopping.is_set():
                LOG.error("plan workers did not start: %r", exc)
            return
        self._ready.set()

    def _pump_events(self) -> None:
        while not self._stopping.is_set():
            try:
                message = self._events.get(timeout=PUMP_POLL_S)
            except queue.Empty:
                continue
            except (EOFError, OSError, BrokenPipeError):
                return  # the manager has gone: stopping
            self._handle(message)

    def _handle(self, message: tuple[Any, ...]) -> None:
        kind, plan_id = message[0], message[1]
        if kind == "running":
            if self.plans.mark_running(plan_id):
                start = {"status": "running", "iteration": 0, "of": 0, "best_cost": None}
                self.hub.publish(plan_id, start)
        elif kind == "progress":
            iteration, of, best_cost = message[2], message[3], message[4]
            if self.plans.update_progress(plan_id, iteration, of, best_cost):
                best = best_cost if math.isfinite(best_cost) else None
                self.hub.publish(
                    plan_id,
                    {"status": "running", "iteration": iteration, "of": of, "best_cost": best},
                )
