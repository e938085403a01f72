"""What runs inside a pool worker process: the progress callback, cancellation, the job call.

The progress queue and the cancel event are multiprocessing manager proxies passed with each
task, so the worker holds no state between jobs.
"""

from __future__ import annotations

import importlib
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

PROGRESS_INTERVAL_S = 0.05


class PlanCancelled(Exception):  # noqa: N818 - it names what happened, like KeyboardInterrupt
    """Raised inside the worker's progress callback when the plan was cancelled."""


class EventQueue(Protocol):
    def put(self, item: tuple[Any, ...]) -> None: ...


class CancelFlag(Protocol):
    def is_set(self) -> bool: ...


ProgressFn = Callable[[int, int, float], None]


@dataclass(frozen=True)
class JobOutcome:
    """What a plan job returns to the service."""

    status: str  # "feasible", "infeasible" or "failed"
    report: dict[str, Any] | None = None
    artifacts: dict[str, bytes] = field(default_factory=dict)
    error: str | None = None
    progress: tuple[int, int, float] | None = None  # the last (iteration, of, best_cost)


JobFn = Callable[[dict[str, Any], ProgressFn], JobOutcome]


class _Progress:
    """Forwards progress (at most every PROGRESS_INTERVAL_S, always the last) and checks cancel."""

    def __init__(self, plan_id: str, events: EventQueue, cancel: CancelFlag) -> None:
        self.plan_id = plan_id
        self.events = events
        self.cancel = cancel
        self.last_sent_s = 0.0
        self.last: tuple[int, int, float] | None = None

    def __call__(self, iteration: int, of: int, best_cost: float) -> None:
        if self.cancel.is_set():
            raise PlanCancelled(self.plan_id)
        self.last = (int(iteration), int(of), float(best_cost))
        now_s = time.monotonic()
        if iteration >= of or now_s - self.last_sent_s >= PROGRESS_INTERVAL_S:
            self.last_sent_s = now_s
            self.events.put(("progress", self.plan_id, int(iteration), int(of), float(best_cost)))


def run_job(
    job: JobFn,
    plan_id: str,
    payload: dict[str, Any],
    events: EventQueue,
    cancel: CancelFlag,
) -> JobOutcome:
    """The task submitted to the pool: announce the start, run the job with progress."""
    if cancel.is_set():
        raise PlanCancelled(plan_id)
    events.put(("running", plan_id))
    progress = _Progress(plan_id, events, cancel)
    outcome = job(payload, progress)
    # Progress and results travel on different pipes: the result carries the last step too.
    return replace(outcome, progress=progress.last)


def lower_priority(niceness: int) -> None:
    """Pool initializer: planning yields the CPU to the API process (keeps requests fast)."""
    if niceness > 0 and hasattr(os, "nice"):
        os.nice(niceness)


def warm_up(module_name: str) -> str:
    """Import the job's module: once this returns, the worker is up and ready to plan."""
    importlib.import_module(module_name)
    return module_name
