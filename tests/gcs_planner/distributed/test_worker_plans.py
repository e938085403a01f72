"""Plans on real `gcs-planner worker` processes (Celery on the real Redis), through the API of a
replica in scale-out mode, on SQLite and PostgreSQL: the replica runs no plan itself, workers do;
cancellation reaches the worker; a killed worker's plan ends on the other, a killed pool process's
plan is re-delivered and taken over; a broker that loses everything loses no plan; each plan has
exactly one final result."""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import redis
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.core.config import Settings
from gcs_planner.distributed.names import Names
from gcs_planner.distributed.plan_tasks import claim_plan
from gcs_planner.jobs.pool import CANCELLED_REASON
from gcs_planner.storage.plans import INTERRUPTED_REASON
from tests import services
from tests.gcs_planner.api.support import plan_body
from tests.gcs_planner.distributed.plan_cluster import (
    FINAL,
    Plans,
    long_body,
    scale_settings,
    wait_for,
    workers,
)
from tests.gcs_planner.jobs.procs import still_running_after


@pytest.fixture
def settings(tmp_path: Path, postgres_url: str, redis_prefix: str) -> Settings:
    """PostgreSQL only: these run real worker processes; the storage they use is tested on
    both databases (test_plan_runs.py)."""
    return scale_settings(tmp_path, postgres_url, redis_prefix)


@pytest.fixture
def plans(settings: Settings) -> Iterator[Plans]:
    table = Plans(settings)
    yield table
    table.close()


@contextmanager
def replica(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as client:
        yield client


def post(client: TestClient, body: dict[str, Any]) -> str:
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    return str(response.json()["id"])


def final_events(settings: Settings, plan_id: str) -> list[dict[str, Any]]:
    """The final-status events in the plan's stream, once there is one: the worker publishes
    the final event just after it stores the final status the test has seen."""

    def read() -> list[dict[str, Any]]:
        client = redis.Redis.from_url(services.redis_url())
        try:
            entries = client.xrange(Names(settings.redis_prefix).plan_stream(plan_id))
        finally:
            client.close()
        events = [json.loads(fields[b"event"]) for _, fields in entries]
        return [event for event in events if event["status"] in FINAL]

    return wait_for(read, bool, timeout_s=10.0)


def ready(client: TestClient) -> bool:
    return client.get("/readyz").status_code == 200


def test_workers_run_the_plans_a_replica_queues(settings: Settings, plans: Plans) -> None:
    with replica(settings) as api:
        body = api.get("/readyz").json()
        assert body == {"status": "not ready", "database": True, "workers": False}
        waiting = post(api, plan_body())
        assert api.get(f"/v1/plans/{waiting}").json()["status"] == "queued"  # no worker here
        with workers(settings, concurrency=2):
            wait_for(lambda: ready(api), bool)
            ids = [waiting, *(post(api, plan_body(seed=seed)) for seed in (2, 3))]
            with api.stream("GET", f"/v1/plans/{ids[1]}/events") as stream:
                names = [line for line in stream.iter_lines() if line.startswith("event: ")]
            assert names[-1] == "event: done"
            for plan_id in ids:
                record = plans.wait_final(plan_id)
                assert record.status == "feasible", record.error
                assert "mission.waypoints" in record.artifacts
                assert len(final_events(settings, plan_id)) == 1
                state = plans.runs.state(plan_id)
                assert state is not None and state.attempts == 1
                assert state.worker is not None and state.worker.startswith("gcs-planner-")
            metrics = api.get("/metrics").text
            assert 'gcs_planner_plan_queue_depth{status="queued"} 0.0' in metrics
        wait_for(lambda: ready(api), lambda up: not up)  # the worker's heartbeat went with it


def test_a_replica_starting_leaves_running_plans_to_their_workers(
    settings: Settings, plans: Plans
) -> None:
    plans.db.create_schema()
    plans.plans.create("elsewhere", long_body())
    token = claim_plan(plans.runs, lambda _: None, "elsewhere", "w@another-host/1", 600.0)
    assert token is not None
    with replica(settings) as api:
        body = api.get("/v1/plans/elsewhere").json()
        assert body["status"] == "running" and body["error"] != INTERRUPTED_REASON


def test_cancel_reaches_a_queued_and_a_running_plan(settings: Settings, plans: Plans) -> None:
    with replica(settings) as api, workers(settings, concurrency=1):
        running = post(api, long_body())
        plans.wait_running(running)
        queued = post(api, plan_body())  # the only worker process is busy
        assert plans.get(queued).status == "queued"
        response = api.delete(f"/v1/plans/{queued}")
        assert response.status_code == 202 and response.json()["status"] == "cancelled"
        response = api.delete(f"/v1/plans/{running}")
        assert response.status_code == 202 and response.json()["status"] == "running"
        record = plans.wait_final(running)
        assert (record.status, record.error) == ("cancelled", CANCELLED_REASON)
        assert record.progress_iteration < record.progress_of  # it stopped mid-run
        after = post(api, plan_body())  # the worker goes on, and drops the cancelled message
        assert plans.wait_final(after).status == "feasible"
        cancelled = plans.get(queued)
        assert (cancelled.status, cancelled.progress_iteration) == ("cancelled", 0)
        for plan_id in (running, queued):
            assert [event["status"] for event in final_events(settings, plan_id)] == ["cancelled"]


def test_a_killed_worker_s_plan_ends_on_the_other_worker(
    settings: Settings, plans: Plans
) -> None:
    with replica(settings) as api, workers(settings, count=2) as started:
        plan_id = post(api, long_body(iterations=12_000))
        first = plans.runs.state(plans.wait_running(plan_id).id)
        assert first is not None and first.worker is not None
        [victim] = [w for w in started if first.worker.startswith(w.node + "/")]
        [other] = [w for w in started if w is not victim]
        pool = victim.pool_pids()
        assert int(first.worker.rpartition("/")[2]) in pool
        victim.kill()  # kill -9 of the worker's main process only
        assert still_running_after(pool, 10.0) == set()  # its plan processes died with it
        record = plans.wait_final(plan_id)
        assert record.status == "feasible", record.error
        state = plans.runs.state(plan_id)
        assert state is not None and state.attempts == 2
        assert state.worker is not None and state.worker.startswith(other.node + "/")
        assert len(final_events(settings, plan_id)) == 1


def test_a_killed_pool_process_is_redelivered_and_taken_over_at_once(
    tmp_path: Path, postgres_url: str, redis_prefix: str
) -> None:
    # A lease far longer than the test's waits: the plan must not wait for it to run out.
    settings = scale_settings(tmp_path, postgres_url, redis_prefix, plan_lease_s=600.0)
    plans = Plans(settings)
    try:
        with replica(settings) as api, workers(settings, concurrency=1):
            plan_id = post(api, long_body(iterations=12_000))
            first = plans.runs.state(plans.wait_running(plan_id).id)
            assert first is not None and first.worker is not None
            os.kill(int(first.worker.rpartition("/")[2]), signal.SIGKILL)
            record = plans.wait_final(plan_id, timeout_s=120.0)
            assert record.status == "feasible", record.error
            state = plans.runs.state(plan_id)
            assert state is not None and state.attempts == 2 and state.worker != first.worker
            assert len(final_events(settings, plan_id)) == 1
    finally:
        plans.close()


def test_a_broker_that_loses_everything_loses_no_plan(settings: Settings, plans: Plans) -> None:
    with replica(settings) as api, workers(settings, concurrency=1):
        ids = [post(api, plan_body(seed=seed)) for seed in range(1, 6)]
        plans.wait_running(ids[0])
        deleted = services.delete_redis_keys(settings.redis_prefix)  # queue, unacked, all
        assert deleted > 0
        for plan_id in ids:
            assert plans.wait_final(plan_id).status == "feasible"
        for plan_id in ids[1:]:  # the first one's events before the flush went with it
            assert len(final_events(settings, plan_id)) == 1
        assert plans.plans.count_active() == 0
