"""Process faults of the plan pool: real spawned workers killed with SIGKILL while they plan.

One dead worker affects only its own plan (which runs once more, then fails named); the other
worker's plan finishes undisturbed; the pool reports not ready until the replacement is up; and
no helper process (a manager) stands between the pool and its workers.
"""

from __future__ import annotations

import os
import signal
import sqlite3
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs_planner.jobs.events import EventHub
from gcs_planner.jobs.pool import WORKER_DIED_REASON, PlanPool
from gcs_planner.jobs.slots import WorkerState
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRecord, PlanRepository
from tests.gcs_planner.jobs import fake_jobs, start_failing_jobs
from tests.gcs_planner.jobs.procs import (
    children_of,
    is_resource_tracker,
    still_running_after,
    wait_for,
)

NICENESS = 3
LONG_STEPS = 150
STEP_MS = 20


@pytest.fixture
def pool(tmp_path: Path) -> Iterator[PlanPool]:
    db = Database(tmp_path / "plans.sqlite3")
    db.create_schema()
    pool = PlanPool(
        PlanRepository(db), EventHub(), fake_jobs.stepping_job, workers=2, niceness=NICENESS
    )
    pool.start()
    try:
        assert pool.wait_ready(60.0)
        yield pool
    finally:
        pool.stop()


def submit(pool: PlanPool, plan_id: str, steps: int = LONG_STEPS) -> None:
    request = {"iterations": steps, "seed": STEP_MS}
    pool.plans.create(plan_id, request)
    pool.submit(plan_id, {"request": request})


def record(pool: PlanPool, plan_id: str) -> PlanRecord:
    found = pool.plans.get(plan_id)
    assert found is not None
    return found


def finished(pool: PlanPool, plan_id: str) -> PlanRecord:
    return wait_for(lambda: record(pool, plan_id), lambda r: r.finished)


def worker_of(pool: PlanPool, plan_id: str) -> WorkerState:
    """The worker running `plan_id`, once it has reported progress."""

    def state() -> WorkerState | None:
        progressing = record(pool, plan_id).progress_iteration >= 2
        running = [s for s in pool.worker_states() if s.plan_id == plan_id]
        return running[0] if running and progressing else None

    found = wait_for(state, lambda s: s is not None)
    assert found is not None and found.pid is not None
    return found


def sigkill(pid: int | None) -> None:
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    assert not still_running_after([pid], timeout_s=10.0)


def test_workers_run_at_the_configured_niceness(pool: PlanPool) -> None:
    pids = [state.pid for state in pool.worker_states()]
    own = os.getpriority(os.PRIO_PROCESS, 0)
    assert len(pids) == 2 and os.getpid() not in pids
    for pid in pids:
        assert pid is not None
        assert os.getpriority(os.PRIO_PROCESS, pid) == min(own + NICENESS, 19)


def test_a_killed_worker_reruns_its_plan_and_spares_the_other(pool: PlanPool) -> None:
    submit(pool, "victim")
    submit(pool, "bystander")
    victim = worker_of(pool, "victim")
    bystander = worker_of(pool, "bystander")
    assert victim.pid != bystander.pid
    sigkill(victim.pid)

    spared = finished(pool, "bystander")
    assert (spared.status, spared.error) == (JobStatus.FEASIBLE, None)
    assert spared.report is not None and spared.report["pid"] == bystander.pid
    assert (spared.progress_iteration, spared.progress_of) == (LONG_STEPS, LONG_STEPS)

    rerun = finished(pool, "victim")
    assert (rerun.status, rerun.error) == (JobStatus.FEASIBLE, None)
    assert rerun.report is not None and rerun.report["pid"] != victim.pid
    assert (rerun.progress_iteration, rerun.progress_of) == (LONG_STEPS, LONG_STEPS)
    assert pool.wait_ready(60.0) and pool.active_count() == 0
    pids = {state.pid for state in pool.worker_states()}
    assert victim.pid not in pids and bystander.pid in pids and len(pids) == 2


def test_a_plan_whose_worker_is_killed_twice_fails_named(pool: PlanPool) -> None:
    submit(pool, "doomed")
    first = worker_of(pool, "doomed")
    sigkill(first.pid)
    second = wait_for(lambda: worker_of(pool, "doomed"), lambda s: s.pid != first.pid)
    sigkill(second.pid)
    doomed = finished(pool, "doomed")
    assert (doomed.status, doomed.error) == (JobStatus.FAILED, WORKER_DIED_REASON)

    submit(pool, "after", steps=3)
    after = finished(pool, "after")
    assert after.status == JobStatus.FEASIBLE
    assert after.report is not None and after.report["pid"] not in (first.pid, second.pid)


def test_the_pool_is_not_ready_until_a_dead_worker_is_replaced(pool: PlanPool) -> None:
    assert pool.ready
    before = {state.pid for state in pool.worker_states()}
    dead = next(iter(before))
    sigkill(dead)
    wait_for(lambda: pool.ready, lambda ready: not ready)
    wait_for(lambda: pool.ready, lambda ready: ready)
    after = {state.pid for state in pool.worker_states()}
    assert dead not in after and len(after) == 2 and None not in after


@pytest.mark.filterwarnings("ignore:resource_tracker. process died unexpectedly")
def test_no_helper_process_stands_between_the_pool_and_its_workers(pool: PlanPool) -> None:
    """The old pool routed progress and cancellation through a multiprocessing manager whose
    death broke every submission. Now the only other child is the stdlib's resource tracker, and
    even its death changes nothing: plans run, and a replacement worker still starts."""
    workers = {state.pid for state in pool.worker_states()}
    others = [pid for pid in children_of(os.getpid()) if pid not in workers]
    assert all(is_resource_tracker(pid) for pid in others), others
    for pid in others:
        sigkill(pid)
    submit(pool, "without-tracker", steps=3)
    assert finished(pool, "without-tracker").status == JobStatus.FEASIBLE

    sigkill(next(iter(workers)))
    wait_for(lambda: pool.ready, lambda ready: not ready)
    assert pool.wait_ready(60.0)
    submit(pool, "new-worker", steps=3)
    assert finished(pool, "new-worker").status == JobStatus.FEASIBLE


def test_a_worker_that_cannot_start_keeps_the_pool_not_ready(tmp_path: Path) -> None:
    db = Database(tmp_path / "plans.sqlite3")
    db.create_schema()
    pool = PlanPool(PlanRepository(db), EventHub(), start_failing_jobs.unloadable_job, workers=1)
    pool.start()
    try:
        pool.plans.create("waiting", {})
        pool.submit("waiting", {"request": {}})
        first = wait_for(lambda: pool.worker_states()[0].pid, lambda pid: pid is not None)
        # it dies while loading the job's module; the slot then waits before the next start
        wait_for(lambda: pool.worker_states()[0].pid, lambda pid: pid is None)
        assert not pool.ready and pool.active_count() == 1
        assert first is not None and not still_running_after([first], timeout_s=10.0)
        assert record(pool, "waiting").status == JobStatus.QUEUED
    finally:
        pool.stop()
    assert not pool.ready


class LockedOnceRepository(PlanRepository):
    """The first `mark_running` meets a database locked for longer than its busy timeout."""

    def __init__(self, db: Database) -> None:
        super().__init__(db)
        self.failures = 0

    def mark_running(self, plan_id: str) -> bool:
        if self.failures == 0:
            self.failures += 1
            raise sqlite3.OperationalError("database is locked")
        return super().mark_running(plan_id)


def test_a_database_error_costs_one_message_not_the_plan(tmp_path: Path) -> None:
    db = Database(tmp_path / "plans.sqlite3")
    db.create_schema()
    plans = LockedOnceRepository(db)
    pool = PlanPool(plans, EventHub(), fake_jobs.stepping_job, workers=1)
    pool.start()
    try:
        assert pool.wait_ready(60.0)
        submit(pool, "unlucky", steps=3)
        unlucky = finished(pool, "unlucky")
        assert unlucky.status == JobStatus.FEASIBLE and plans.failures == 1
        assert pool.active_count() == 0 and pool.ready
    finally:
        pool.stop()
