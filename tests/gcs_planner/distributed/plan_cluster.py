"""Helpers of the scale-out plan tests: settings on the real Redis and a real database, and
`gcs-planner worker` processes (each in its own process group, killed at the end)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import redis

from gcs_planner.core.config import Settings
from gcs_planner.distributed.names import Names
from gcs_planner.storage.db import Database
from gcs_planner.storage.plan_runs import PlanRunRepository
from gcs_planner.storage.plans import PlanRecord, PlanRepository
from tests import services
from tests.gcs_planner.api.support import make_settings, plan_body, scenario, tiny_grid
from tests.gcs_planner.jobs.procs import children_of, is_resource_tracker

REPO = Path(__file__).resolve().parents[3]
LEASE_S = 2.0  # a dead worker's plan runs again soon after
SWEEP_S = 0.5
START_TIMEOUT_S = 60.0
WAIT_S = 90.0
FINAL = {"feasible", "infeasible", "failed", "cancelled"}
T = TypeVar("T")


def scale_settings(tmp_path: Path, database: str, redis_prefix: str, **overrides: Any) -> Settings:
    """Scale-out settings on `database` (a SQLite file or a PostgreSQL URL)."""
    target: dict[str, Any] = (
        {"database_url": database}
        if "://" in database
        else {"database_url": None, "db_path": Path(database)}
    )
    values: dict[str, Any] = {
        **target,
        "broker_url": services.redis_url(),
        "redis_prefix": redis_prefix,
        "plan_lease_s": LEASE_S,
        "sweep_interval_s": SWEEP_S,
        "max_iterations": 200_000,
        "max_concurrent_jobs": 64,
        **overrides,
    }
    return make_settings(tmp_path, **values)


def worker_env(settings: Settings) -> dict[str, str]:
    env = {key: value for key, value in os.environ.items() if not key.startswith("GCS_PLANNER_")}
    env.update(
        GCS_PLANNER_BROKER_URL=str(settings.broker_url),
        GCS_PLANNER_REDIS_PREFIX=settings.redis_prefix,
        GCS_PLANNER_PLAN_LEASE_S=str(settings.plan_lease_s),
        GCS_PLANNER_WORKER_NICENESS="0",  # niced workers starve on a loaded test machine
    )
    if settings.database_url is not None:
        env["GCS_PLANNER_DATABASE_URL"] = settings.database_url
    else:
        env["GCS_PLANNER_DB_PATH"] = str(settings.database_path)
    return env


def long_body(iterations: int = 200_000) -> dict[str, Any]:
    """A real plan on a tiny terrain that runs for a while (about 3000 iterations a second)."""
    return plan_body(scenario=scenario(tiny_grid()), particles=100, iterations=iterations, nodes=4)


class WorkerProcess:
    """`gcs-planner worker` in its own process group."""

    def __init__(self, settings: Settings, concurrency: int = 1) -> None:
        self.settings = settings
        self.names = Names(settings.redis_prefix)
        command = [sys.executable, "-m", "gcs_planner", "worker", "--log-level", "warning"]
        self.process = subprocess.Popen(
            [*command, "--concurrency", str(concurrency)],
            cwd=REPO,
            env=worker_env(settings),
            start_new_session=True,
        )

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def node(self) -> str:
        return f"gcs-planner-{self.pid}@{socket.gethostname()}"

    def wait_ready(self) -> None:
        client = redis.Redis.from_url(services.redis_url())
        key = self.names.worker_heartbeat(self.node)
        try:
            deadline = time.monotonic() + START_TIMEOUT_S
            while not client.exists(key):
                if self.process.poll() is not None:
                    raise AssertionError(f"the worker exited with {self.process.returncode}")
                if time.monotonic() > deadline:
                    raise AssertionError("the worker's heartbeat never appeared")
                time.sleep(0.05)
        finally:
            client.close()

    def pool_pids(self) -> list[int]:
        return [pid for pid in children_of(self.pid) if not is_resource_tracker(pid)]

    def kill(self) -> None:
        """SIGKILL of the main process only: its pool processes must follow by themselves."""
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signal.SIGKILL)
        self.process.wait(30)

    def close(self) -> None:
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.pid, signal.SIGKILL)
            self.process.wait(30)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.pid, signal.SIGKILL)  # pool processes orphaned by a kill()


@contextlib.contextmanager
def workers(
    settings: Settings, count: int = 1, concurrency: int = 1
) -> Iterator[list[WorkerProcess]]:
    started = [WorkerProcess(settings, concurrency) for _ in range(count)]
    try:
        for worker in started:
            worker.wait_ready()
        yield started
    finally:
        for worker in started:
            worker.close()


def wait_for(read: Callable[[], T], done: Callable[[T], bool], timeout_s: float = WAIT_S) -> T:
    deadline = time.monotonic() + timeout_s
    while True:
        value = read()
        if done(value):
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out; last value {value!r}")
        time.sleep(0.05)


class Plans:
    """The plans table as the tests read it."""

    def __init__(self, settings: Settings) -> None:
        self.db = Database(settings.database)
        self.plans = PlanRepository(self.db)
        self.runs = PlanRunRepository(self.db)

    def get(self, plan_id: str) -> PlanRecord:
        record = self.plans.get(plan_id)
        assert record is not None
        return record

    def wait_final(self, plan_id: str, timeout_s: float = WAIT_S) -> PlanRecord:
        return wait_for(lambda: self.get(plan_id), lambda r: r.status in FINAL, timeout_s)

    def wait_running(self, plan_id: str, timeout_s: float = WAIT_S) -> PlanRecord:
        """Until the plan has made a step (its worker is known)."""
        return wait_for(
            lambda: self.get(plan_id),
            lambda r: r.status in FINAL or (r.status == "running" and r.progress_iteration > 0),
            timeout_s,
        )

    def close(self) -> None:
        self.db.dispose()
