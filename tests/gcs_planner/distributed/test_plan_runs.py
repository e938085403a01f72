"""Claim, lease and final-result guards of plan runs (scale-out mode), on SQLite and PostgreSQL:
one run holds a plan at a time, only it stores progress and the result, exactly one final result
per plan whatever the deliveries, and dead runs are taken over or failed as the pool would."""

from __future__ import annotations

import json
import socket
import subprocess
from collections.abc import Iterator

import pytest
import sqlalchemy as sa

from gcs_planner.distributed.plan_tasks import claim_plan, holder_gone
from gcs_planner.jobs.pool import CANCELLED_REASON, WORKER_DIED_REASON
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plan_runs import PlanRunRepository
from gcs_planner.storage.plans import PlanRepository

LEASE_S = 30.0
HOST = socket.gethostname()
WORKER_A = "gcs-planner-1@elsewhere-a/100"
WORKER_B = "gcs-planner-2@elsewhere-b/200"


@pytest.fixture
def db(database_url: str) -> Iterator[Database]:
    database = Database(database_url)
    database.create_schema()
    yield database
    database.dispose()


class Published:
    def __init__(self) -> None:
        self.plans: list[str] = []

    def __call__(self, plan_id: str) -> None:
        self.plans.append(plan_id)


def make_plan(db: Database, plan_id: str = "p1") -> tuple[PlanRepository, PlanRunRepository]:
    plans = PlanRepository(db)
    plans.create(plan_id, {"algorithm": "ipso"})
    return plans, PlanRunRepository(db)


def expire(runs: PlanRunRepository, plan_id: str) -> None:
    """The lease runs out (as when its worker stops renewing it)."""
    assert runs.renew_lease(plan_id, _token(runs, plan_id), -1.0).held


def _token(runs: PlanRunRepository, plan_id: str) -> str:
    state = runs.state(plan_id)
    assert state is not None and state.run_token is not None
    return state.run_token


def exited_pid() -> int:
    """The pid of a process of this machine that has ended (and been reaped)."""
    process = subprocess.Popen(["true"])
    process.wait()
    return process.pid


def test_one_run_claims_a_queued_plan_and_a_second_delivery_is_dropped(db: Database) -> None:
    _, runs = make_plan(db)
    published = Published()
    token = claim_plan(runs, published, "p1", WORKER_A, LEASE_S)
    assert token is not None
    assert claim_plan(runs, published, "p1", WORKER_B, LEASE_S) is None  # live lease elsewhere
    state = runs.state("p1")
    assert state is not None
    assert (state.status, state.run_token, state.worker, state.attempts) == (
        JobStatus.RUNNING,
        token,
        WORKER_A,
        1,
    )
    assert published.plans == []


def test_only_the_run_holding_the_token_stores_progress_and_the_result(db: Database) -> None:
    plans, runs = make_plan(db)
    token = claim_plan(runs, Published(), "p1", WORKER_A, LEASE_S)
    assert token is not None
    assert not runs.update_progress("p1", "another-token", 5, 10, 1.0)
    assert runs.update_progress("p1", token, 5, 10, 2.0)
    assert not runs.update_progress("p1", token, 4, 10, 1.0)  # older than the stored step
    assert not runs.finish_run("p1", "another-token", JobStatus.FEASIBLE, {"by": "other"})
    artifacts = {"plot.png": b"png"}
    assert runs.finish_run(
        "p1", token, JobStatus.FEASIBLE, {"by": "a"}, None, artifacts, progress=(10, 10, 0.5)
    )
    assert not runs.finish_run("p1", token, JobStatus.FAILED, {"by": "a again"})  # once only
    record = plans.get("p1")
    assert record is not None
    assert record.status == JobStatus.FEASIBLE and record.report == {"by": "a"}
    assert (record.progress_iteration, record.progress_of, record.progress_best_cost) == (
        10,
        10,
        0.5,
    )
    assert record.artifacts == ("plot.png",)
    assert not runs.renew_lease("p1", token, LEASE_S).held
    assert claim_plan(runs, Published(), "p1", WORKER_B, LEASE_S) is None  # final: dropped


def test_an_expired_run_is_taken_over_and_the_old_run_stores_nothing(db: Database) -> None:
    plans, runs = make_plan(db)
    old = claim_plan(runs, Published(), "p1", WORKER_A, LEASE_S)
    assert old is not None
    assert runs.update_progress("p1", old, 7, 10, 3.0)
    expire(runs, "p1")
    new = claim_plan(runs, Published(), "p1", WORKER_B, LEASE_S)
    assert new is not None and new != old
    state = runs.state("p1")
    assert state is not None and (state.worker, state.attempts) == (WORKER_B, 2)
    record = plans.get("p1")
    assert record is not None and record.progress_iteration == 0  # the new run starts afresh
    renewal = runs.renew_lease("p1", old, LEASE_S)
    assert not renewal.held
    assert not runs.update_progress("p1", old, 9, 10, 1.0)
    assert not runs.finish_run("p1", old, JobStatus.FEASIBLE, {"by": "old"})
    assert runs.finish_run("p1", new, JobStatus.INFEASIBLE, {"by": "new"})
    record = plans.get("p1")
    assert record is not None and record.report == {"by": "new"}


def test_a_plan_whose_runs_died_twice_fails_as_in_the_local_pool(db: Database) -> None:
    plans, runs = make_plan(db)
    published = Published()
    assert claim_plan(runs, published, "p1", WORKER_A, LEASE_S) is not None
    expire(runs, "p1")
    assert claim_plan(runs, published, "p1", WORKER_B, LEASE_S) is not None
    expire(runs, "p1")
    assert claim_plan(runs, published, "p1", WORKER_A, LEASE_S) is None
    record = plans.get("p1")
    assert record is not None
    assert (record.status, record.error) == (JobStatus.FAILED, WORKER_DIED_REASON)
    assert published.plans == ["p1"]  # its final event


def test_a_dead_pool_process_of_this_machine_is_taken_over_at_once(db: Database) -> None:
    _, runs = make_plan(db)
    dead = f"gcs-planner-1@{HOST}/{exited_pid()}"
    assert holder_gone(dead)
    assert not holder_gone(f"gcs-planner-1@{HOST}/1")  # init: alive
    assert not holder_gone(f"gcs-planner-1@elsewhere/{exited_pid()}")  # not this machine's
    first = claim_plan(runs, Published(), "p1", dead, LEASE_S)
    assert first is not None
    second = claim_plan(runs, Published(), "p1", WORKER_B, LEASE_S)  # lease still live
    assert second is not None and second != first
    state = runs.state("p1")
    assert state is not None and (state.worker, state.attempts) == (WORKER_B, 2)


def test_a_queued_plan_asked_to_cancel_ends_cancelled_instead_of_running(db: Database) -> None:
    plans, runs = make_plan(db)
    assert plans.request_cancel("p1")
    published = Published()
    assert claim_plan(runs, published, "p1", WORKER_A, LEASE_S) is None
    record = plans.get("p1")
    assert record is not None
    assert (record.status, record.error) == (JobStatus.CANCELLED, CANCELLED_REASON)
    assert published.plans == ["p1"]


def test_renewal_reports_cancellation_and_end_queued_spares_a_started_plan(
    db: Database,
) -> None:
    plans, runs = make_plan(db)
    token = claim_plan(runs, Published(), "p1", WORKER_A, LEASE_S)
    assert token is not None
    assert not runs.renew_lease("p1", token, LEASE_S).cancel_requested
    assert plans.request_cancel("p1")
    assert not runs.end_queued("p1", JobStatus.CANCELLED, CANCELLED_REASON)  # it runs
    renewal = runs.renew_lease("p1", token, LEASE_S)
    assert renewal.held and renewal.cancel_requested


def test_requeue_of_an_expired_run_is_guarded_by_its_lease(db: Database) -> None:
    plans, runs = make_plan(db)
    token = claim_plan(runs, Published(), "p1", WORKER_A, LEASE_S)
    assert token is not None
    assert runs.expired_runs() == []
    expire(runs, "p1")
    [state] = runs.expired_runs()
    assert runs.renew_lease("p1", token, LEASE_S).held  # the worker was only late
    assert not runs.requeue_expired(state)
    expire(runs, "p1")
    [state] = runs.expired_runs()
    assert runs.requeue_expired(state)
    record = plans.get("p1")
    assert record is not None and record.status == JobStatus.QUEUED
    again = runs.state("p1")
    assert again is not None and (again.run_token, again.worker, again.attempts) == (None, None, 1)
    assert not runs.finish_run("p1", token, JobStatus.FEASIBLE)


def test_a_replan_is_never_claimed_nor_swept_by_the_plan_workers(db: Database) -> None:
    plans = PlanRepository(db)
    runs = PlanRunRepository(db)
    plans.create("r1", {"algorithm": "ipso", "replan": {"vehicle": "copter"}})
    plans.create("r2", {"algorithm": "ipso", "replan": {"vehicle": "copter"}})
    assert plans.mark_running("r2")  # as the vehicles process runs it: no lease
    assert claim_plan(runs, Published(), "r1", WORKER_A, LEASE_S) is None
    assert runs.expired_runs() == []
    assert runs.queued_before("9999") == []
    record = plans.get("r1")
    assert record is not None and record.status == JobStatus.QUEUED


def test_the_migration_tells_existing_replans_by_their_request(database_url: str) -> None:
    from gcs_planner.storage import migrate
    from gcs_planner.storage.schema import plans as table

    db = Database(database_url)
    if db.path is not None:
        db.path.parent.mkdir(parents=True, exist_ok=True)
    migrate.upgrade(db, "0002")
    rows = {
        "plain": {"algorithm": "ipso", "scenario": {"name": '"replan": {'}},
        "replan": {"algorithm": "ipso", "replan": {"vehicle": "copter"}},
    }
    columns = ("id", "created_at", "updated_at", "status", "request_json")
    with db.connect() as conn:
        for plan_id, request in rows.items():
            values = (plan_id, "t", "t", "queued", json.dumps(request))
            conn.execute(sa.insert(sa.table("plans", *map(sa.column, columns))).values(
                dict(zip(columns, values, strict=True))
            ))
    migrate.upgrade(db)
    with db.connect() as conn:
        kinds = dict(conn.execute(sa.select(table.c.id, table.c.kind)).all())
    assert kinds == {"plain": "plan", "replan": "replan"}
    db.dispose()
