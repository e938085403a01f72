"""The plans table: status transitions, progress, artifacts, paging and restart recovery."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import INTERRUPTED_REASON, PlanRepository, json_safe

QUEUED, RUNNING = JobStatus.QUEUED, JobStatus.RUNNING
FEASIBLE, FAILED, CANCELLED = JobStatus.FEASIBLE, JobStatus.FAILED, JobStatus.CANCELLED


@pytest.fixture
def plans(database_url: str) -> Iterator[PlanRepository]:
    db = Database(database_url)
    db.create_schema()
    yield PlanRepository(db)
    db.dispose()


def test_schema_is_in_wal_mode_and_folder_created(tmp_path: Path) -> None:
    db = Database(tmp_path / "a" / "b" / "x.sqlite3")
    db.create_schema()
    assert db.journal_mode() == "wal"
    assert db.ping()


def test_ping_fails_on_a_file_that_is_not_a_database(tmp_path: Path) -> None:
    path = tmp_path / "garbage.sqlite3"
    path.write_bytes(b"this is not sqlite" * 100)
    assert not Database(path).ping()


def test_lifecycle_queued_running_feasible(plans: PlanRepository) -> None:
    plans.create("p1", {"particles": 30})
    record = plans.get("p1")
    assert record is not None and record.status == QUEUED and record.request == {"particles": 30}
    assert plans.mark_running("p1")
    assert plans.update_progress("p1", 3, 10, 123.5)
    record = plans.get("p1")
    assert record is not None
    assert (record.status, record.progress_iteration, record.progress_of) == (RUNNING, 3, 10)
    assert record.progress_best_cost == 123.5
    assert plans.finish("p1", FEASIBLE, {"cost": 1.0}, None, {"plot.png": b"\x89PNG"})
    record = plans.get("p1")
    assert record is not None and record.finished
    assert record.report == {"cost": 1.0} and record.artifacts == ("plot.png",)
    assert plans.artifact("p1", "plot.png") == b"\x89PNG"
    assert plans.artifact("p1", "path.kml") is None


def test_a_finished_plan_is_never_reopened(plans: PlanRepository) -> None:
    plans.create("p1", {})
    plans.finish("p1", CANCELLED, error="cancelled by request")
    assert not plans.update_progress("p1", 5, 10, 1.0)
    assert not plans.mark_running("p1")
    assert not plans.finish("p1", FEASIBLE, {"x": 1})
    record = plans.get("p1")
    assert record is not None and record.status == CANCELLED and record.report is None


def test_infinite_costs_are_stored_as_none(plans: PlanRepository) -> None:
    plans.create("p1", {})
    plans.update_progress("p1", 1, 10, math.inf)
    record = plans.get("p1")
    assert record is not None and record.progress_best_cost is None
    plans.finish("p1", FEASIBLE, {"cost": math.nan, "parts": [math.inf, 2.0]})
    record = plans.get("p1")
    assert record is not None and record.report == {"cost": None, "parts": [None, 2.0]}


def test_final_status_is_checked(plans: PlanRepository) -> None:
    plans.create("p1", {})
    with pytest.raises(ValueError, match="final status"):
        plans.finish("p1", RUNNING)


def test_paging_is_newest_first_with_total(plans: PlanRepository) -> None:
    for index in range(5):
        plans.create(f"p{index}", {"index": index})
    page, total = plans.page(limit=2, offset=1)
    assert total == 5
    assert [record.id for record in page] == ["p3", "p2"]
    page, _ = plans.page(limit=10, offset=4)
    assert [record.id for record in page] == ["p0"]


def test_restart_fails_running_requeues_queued_and_keeps_finished(plans: PlanRepository) -> None:
    plans.create("done", {})
    plans.finish("done", FEASIBLE, {"ok": True})
    plans.create("running", {})
    plans.mark_running("running")
    plans.create("waiting", {})
    plans.create("cancel-me", {})
    plans.request_cancel("cancel-me")
    requeue = plans.recover_after_restart()
    assert [record.id for record in requeue] == ["waiting"]
    statuses = {r.id: (r.status, r.error) for r in plans.page(10, 0)[0]}
    assert statuses["done"] == (FEASIBLE, None)
    assert statuses["running"] == (FAILED, INTERRUPTED_REASON)
    assert statuses["cancel-me"][0] == CANCELLED
    assert plans.count_active() == 1


def test_json_safe_keeps_finite_values() -> None:
    assert json_safe({"a": (1, 2.5, "x"), "b": None}) == {"a": [1, 2.5, "x"], "b": None}


def test_a_late_progress_step_never_moves_progress_back(plans: PlanRepository) -> None:
    plans.create("p1", {})
    assert plans.update_progress("p1", 8, 8, 125.0)
    assert not plans.update_progress("p1", 1, 8, 1000.0)
    record = plans.get("p1")
    assert record is not None
    assert (record.progress_iteration, record.progress_best_cost) == (8, 125.0)


def test_a_plan_whose_worker_died_is_queued_again_from_the_start(plans: PlanRepository) -> None:
    plans.create("p1", {})
    plans.mark_running("p1")
    plans.update_progress("p1", 7, 10, 50.0)
    assert plans.requeue("p1")
    record = plans.get("p1")
    assert record is not None and record.status is QUEUED
    assert (record.progress_iteration, record.progress_of, record.progress_best_cost) == (
        0,
        0,
        None,
    )
    assert plans.mark_running("p1") and plans.update_progress("p1", 1, 10, 90.0)
    plans.finish("p1", FEASIBLE)
    assert not plans.requeue("p1")
    record = plans.get("p1")
    assert record is not None and record.status is FEASIBLE


def test_statuses_read_back_as_the_enum(plans: PlanRepository) -> None:
    plans.create("p1", {})
    record = plans.get("p1")
    assert record is not None and isinstance(record.status, JobStatus)
    assert not record.finished
    with pytest.raises(ValueError, match="final status"):
        plans.finish("p1", JobStatus.QUEUED)
