"""What the pool and a worker process say to each other over the worker's pipe.

One duplex pipe per worker: the pool sends `RunJob` and `CancelJob`; the worker answers with
`WorkerReady` once, then for each job `JobStarted`, `JobProgress`..., and one of `JobDone`,
`JobCancelled` or `JobFailed`. A worker runs one job at a time, so messages need no sequence.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gcs_planner.jobs.worker import JobFn, JobOutcome


# pool -> worker -----------------------------------------------------------------------------


@dataclass(frozen=True)
class RunJob:
    plan_id: str
    payload: dict[str, Any]
    job: JobFn  # a top-level function: it is pickled by reference


@dataclass(frozen=True)
class CancelJob:
    plan_id: str


# worker -> pool -----------------------------------------------------------------------------


@dataclass(frozen=True)
class WorkerReady:
    pid: int


@dataclass(frozen=True)
class WorkerStartFailed:
    error: str


@dataclass(frozen=True)
class JobStarted:
    plan_id: str


@dataclass(frozen=True)
class JobProgress:
    plan_id: str
    iteration: int
    of: int
    best_cost: float
    best_path: list[list[float]] | None = None  # thinned [x_m, y_m] of the current best


@dataclass(frozen=True)
class JobDone:
    plan_id: str
    outcome: JobOutcome


@dataclass(frozen=True)
class JobCancelled:
    plan_id: str


@dataclass(frozen=True)
class JobFailed:
    plan_id: str
    error: str  # "ExceptionType: message"


ToWorker = RunJob | CancelJob
JobEnd = JobDone | JobCancelled | JobFailed
FromWorker = (
    WorkerReady | WorkerStartFailed | JobStarted | JobProgress | JobDone | JobCancelled | JobFailed
)
