"""A job module that imports in the test process but not in a worker: fault injection for a
worker that can never start (the pool must stay not ready and retry with a growing delay)."""

from __future__ import annotations

import multiprocessing
from typing import Any

from gcs_planner.jobs.worker import JobOutcome, ProgressFn

if multiprocessing.parent_process() is not None:
    raise RuntimeError("this job cannot be loaded in a worker")


def unloadable_job(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    raise AssertionError("never runs")
