"""The plan worker pool with real spawned worker processes and a real SQLite file."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from gcs_planner.jobs.events import EventHub
from gcs_planner.jobs.pool import CANCELLED_REASON, WORKER_DIED_REASON, PlanPool
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRecord, PlanRepository
from tests.gcs_planner.jobs import fake_jobs

WAIT_S = 60.0


@pytest.fixture(scope="module")
def pool(tmp_path_factory: pytest.TempPathFactory) -> Iterator[PlanPool]:
    db = Database(tmp_path_factory.mktemp("pool") / "plans.sqlite3")
    db.create_schema()
    pool = PlanPool(PlanRepository(db), EventHub(), fake_jobs.stepping_job, workers=1)
    pool.start()
    try:
        assert pool.wait_ready(WAIT_S)
        yield pool
    finally:
        pool.stop()


def wait_for(
    read: Callable[[], PlanRecord | None], done: Callable[[PlanRecord], bool]
) -> PlanRecord:
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        record = read()
        if record is not None and done(record):
            return record
        time.sleep(0.02)
    raise AssertionError(f"timed out; last state {read()}")


def submit(pool: PlanPool, plan_id: str, steps: int, step_ms: int, job: Any = None) -> None:
    request = {"iterations": steps, "seed": step_ms}
    pool.plans.create(plan_id, request)
    if job is not None:
        pool.job = job
    try:
        pool.submit(plan_id, {"request": request})
    finally:
        pool.job = fake_jobs.stepping_job


def test_a_plan_runs_in_a_worker_process_and_stores_its_result(pool: PlanPool) -> None:
    submit(pool, "ok", steps=5, step_ms=0)
    record = wait_for(lambda: pool.plans.get("ok"), lambda r: r.finished)
    assert record.status == "feasible"
    assert record.report is not None and record.report["pid"] != os.getpid()
    assert (record.progress_iteration, record.progress_of) == (5, 5)
    assert record.progress_best_cost == pytest.approx(200.0)
    assert pool.plans.artifact("ok", "plot.png") == b"\x89PNG\r\n\x1a\n"
    assert pool.active_count() == 0


def test_a_running_plan_is_cancelled(pool: PlanPool) -> None:
    submit(pool, "long", steps=2000, step_ms=20)
    wait_for(lambda: pool.plans.get("long"), lambda r: r.progress_iteration >= 2)
    assert pool.cancel("long")
    record = wait_for(lambda: pool.plans.get("long"), lambda r: r.finished)
    assert (record.status, record.error) == ("cancelled", CANCELLED_REASON)
    assert record.progress_iteration < 2000


def test_a_queued_plan_is_cancelled_before_it_starts(pool: PlanPool) -> None:
    submit(pool, "first", steps=2000, step_ms=10)
    submit(pool, "second", steps=5, step_ms=0)
    assert pool.cancel("second")
    second = wait_for(lambda: pool.plans.get("second"), lambda r: r.finished)
    assert second.status == "cancelled" and second.progress_iteration == 0
    pool.cancel("first")
    wait_for(lambda: pool.plans.get("first"), lambda r: r.finished)


def test_an_exception_in_the_job_fails_the_plan_with_its_reason(pool: PlanPool) -> None:
    submit(pool, "broken", steps=1, step_ms=0, job=fake_jobs.failing_job)
    record = wait_for(lambda: pool.plans.get("broken"), lambda r: r.finished)
    assert record.status == "failed"
    assert record.error == "RuntimeError: the planner broke"


def test_a_dead_worker_fails_its_plan_and_the_pool_recovers(pool: PlanPool) -> None:
    submit(pool, "crash", steps=1, step_ms=0, job=fake_jobs.crashing_job)
    record = wait_for(lambda: pool.plans.get("crash"), lambda r: r.finished)
    assert (record.status, record.error) == ("failed", WORKER_DIED_REASON)
    submit(pool, "after-crash", steps=3, step_ms=0)
    record = wait_for(lambda: pool.plans.get("after-crash"), lambda r: r.finished)
    assert record.status == "feasible"


def test_cancel_of_an_unknown_plan_is_refused(pool: PlanPool) -> None:
    assert not pool.cancel("never-submitted")
