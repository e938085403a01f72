"""Stand-in plan jobs for the worker-pool tests (`test_pool.py`) only; the API tests run the real
job (`gcs_planner.jobs.plan_job.run_plan_job`).

`failing_job` and `crashing_job` are fault injection: a real planner cannot be made to raise or to
kill its worker process on demand. `stepping_job` drives the pool's lifecycle, progress and
cancellation: `payload["request"]` is `{"iterations": steps, "seed": milliseconds per step}`.
They run in spawned worker processes, so they are top-level functions of an importable module.
"""

from __future__ import annotations

import os
import time
from typing import Any

from gcs_planner.jobs.status import JobStatus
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
    return JobOutcome(status=JobStatus.FEASIBLE, report=report, artifacts=artifacts)


def failing_job(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    """Fault injection: the job raises, as a planner bug would."""
    raise RuntimeError("the planner broke")


def crashing_job(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    """Fault injection: the worker process dies mid-job (as on a segfault or the OOM killer)."""
    os._exit(3)
