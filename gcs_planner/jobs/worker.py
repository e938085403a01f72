"""The job contract and the loop that runs inside a plan worker process.

A worker is a spawned process with one duplex pipe to the pool (`gcs_planner.jobs.messages`). It
arms its lifeline (it dies with the server), lowers its priority, imports the job's module (the
warm-up), says `WorkerReady`, then runs one `RunJob` at a time. Cancellation arrives on the same
pipe and is noticed by the progress callback, which raises `PlanCancelled` inside the job.
"""

from __future__ import annotations

import importlib
import logging
import os
import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from multiprocessing.connection import Connection
from typing import Any, Protocol, runtime_checkable

from gcs_planner.jobs import lifeline
from gcs_planner.jobs.messages import (
    CancelJob,
    JobCancelled,
    JobDone,
    JobEnd,
    JobFailed,
    JobProgress,
    JobStarted,
    RunJob,
    WorkerReady,
    WorkerStartFailed,
)
from gcs_planner.jobs.status import JobStatus

LOG = logging.getLogger(__name__)
PROGRESS_INTERVAL_S = 0.05
PATH_INTERVAL_S = 0.25  # the best path rides on a progress message at most this often


class PlanCancelled(Exception):  # noqa: N818 - it names what happened, like KeyboardInterrupt
    """Raised inside the worker's progress callback when the plan was cancelled."""


ProgressFn = Callable[[int, int, float], None]


@runtime_checkable
class PathProgress(Protocol):
    """A progress callback that also takes the current best nodes ((n, >= 2) array, x_m, y_m)."""

    def __call__(self, iteration: int, of: int, best_cost: float) -> None: ...

    def best_path(self, nodes: Any) -> None: ...


@dataclass(frozen=True)
class JobOutcome:
    """What a plan job returns to the service."""

    status: JobStatus  # FEASIBLE, INFEASIBLE or FAILED
    report: dict[str, Any] | None = None
    artifacts: dict[str, bytes] = field(default_factory=dict)
    error: str | None = None
    progress: tuple[int, int, float] | None = None  # the last (iteration, of, best_cost)


JobFn = Callable[[dict[str, Any], ProgressFn], JobOutcome]


@dataclass(frozen=True)
class WorkerConfig:
    parent_pid: int
    niceness: int
    job_module: str  # imported before the worker says it is ready


class _Progress:
    """Forwards progress (at most every PROGRESS_INTERVAL_S, always the last) and checks cancel."""

    def __init__(self, plan_id: str, conn: Connection) -> None:
        self.plan_id = plan_id
        self.conn = conn
        self.cancelled = False
        self.last_sent_s = 0.0
        self.last: tuple[int, int, float] | None = None
        self.last_path_s = 0.0
        self.pending_path: list[list[float]] | None = None

    def cancel_arrived(self) -> bool:
        while not self.cancelled and self.conn.poll():
            message = self.conn.recv()
            self.cancelled = isinstance(message, CancelJob) and message.plan_id == self.plan_id
        return self.cancelled

    def __call__(self, iteration: int, of: int, best_cost: float) -> None:
        if self.cancel_arrived():
            raise PlanCancelled(self.plan_id)
        self.last = (int(iteration), int(of), float(best_cost))
        now_s = time.monotonic()
        if iteration >= of or now_s - self.last_sent_s >= PROGRESS_INTERVAL_S:
            self.last_sent_s = now_s
            path, self.pending_path = self.pending_path, None
            self.conn.send(JobProgress(self.plan_id, *self.last, best_path=path))

    def best_path(self, nodes: Any) -> None:
        """Keep the best nodes' (x_m, y_m), to 0.1 m, for the next progress message when the
        last path went out at least PATH_INTERVAL_S ago."""
        now_s = time.monotonic()
        if now_s - self.last_path_s >= PATH_INTERVAL_S:
            self.last_path_s = now_s
            self.pending_path = [[round(float(x), 1), round(float(y), 1)] for x, y, *_ in nodes]


def worker_main(conn: Connection, config: WorkerConfig) -> None:
    """The worker process's target: serve jobs until the pool closes the pipe."""
    lifeline.arm(config.parent_pid)
    lower_priority(config.niceness)
    try:
        importlib.import_module(config.job_module)
    except Exception as exc:  # noqa: BLE001 - the pool logs it and keeps the worker slot down
        conn.send(WorkerStartFailed(f"{type(exc).__name__}: {exc}"))
        return
    conn.send(WorkerReady(os.getpid()))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return  # the pool has gone
        if isinstance(message, RunJob):
            _send_end(conn, run_job(message, conn))
        # a CancelJob for a job that already ended needs nothing


def _send_end(conn: Connection, end: JobEnd) -> None:
    try:
        conn.send(end)  # pickles completely before it writes: a failure leaves the pipe intact
    except (pickle.PicklingError, TypeError, AttributeError) as exc:
        conn.send(JobFailed(end.plan_id, f"the job's result cannot be sent: {exc}"))


def run_job(message: RunJob, conn: Connection) -> JobEnd:
    """Run one job; the returned message ends it (`JobStarted` and progress are sent on the way)."""
    progress = _Progress(message.plan_id, conn)
    if progress.cancel_arrived():
        return JobCancelled(message.plan_id)
    conn.send(JobStarted(message.plan_id))
    try:
        outcome = message.job(message.payload, progress)
    except PlanCancelled:
        return JobCancelled(message.plan_id)
    except Exception as exc:  # a planner bug fails this plan, not the worker
        LOG.warning("plan %s failed in the worker", message.plan_id, exc_info=True)
        return JobFailed(message.plan_id, f"{type(exc).__name__}: {exc}")
    # The result carries the last step too: the final progress message may have been skipped.
    return JobDone(message.plan_id, replace(outcome, progress=progress.last))


def lower_priority(niceness: int) -> None:
    """Planning yields the CPU to the API process (keeps requests fast)."""
    if niceness > 0 and hasattr(os, "nice"):
        os.nice(niceness)
