"""Plan job functions for testing the pool and the API lifecycle without the planner.

They run in spawned worker processes, so they are top-level functions of an importable module.
`payload["request"]` is the API's plan request: `iterations` steps of `seed` milliseconds each.
"""

from __future__ import annotations

import os
import time
from typing import Any

from gcs_planner.jobs.worker import JobOutcome, ProgressFn


def stepping_job(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    """Report `iterations` steps with a falling cost, then finish feasible with two artifacts."""
    request = payload["request"]
    steps = int(request["iterations"])
    step_s = int(request.get("seed", 0)) / 1000.0
    for iteration in range(1, steps + 1):
        time.sleep(step_s)
        progress(iteration, steps, 1000.0 / iteration)
    report = {"iterations": steps, "cost": 1000.0 / steps, "pid": os.getpid()}
    artifacts = {
        "mission.waypoints": b"QGC WPL 110\n",
        "plot.png": b"\x89PNG\r\n\x1a\n",
    }
    return JobOutcome(status="feasible", report=report, artifacts=artifacts)


def failing_job(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    raise RuntimeError("the planner broke")


def crashing_job(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    os._exit(3)
