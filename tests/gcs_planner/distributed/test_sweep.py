"""The sweep on the real Redis broker and both databases: queued plans the broker lost are sent
again (those it still holds, queued or delivered, are not), running plans of dead workers go back
to the queue or fail after two attempts, and one sweep runs at a time."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import redis

from gcs_planner.distributed.celery_app import PlannerCelery, make_celery
from gcs_planner.distributed.events import RedisPlanEvents
from gcs_planner.distributed.plan_queue import limits_of
from gcs_planner.distributed.plan_tasks import claim_plan, enqueue_plan, record_publisher
from gcs_planner.distributed.sweep import PlanSweep, messages_in_broker
from gcs_planner.jobs.pool import WORKER_DIED_REASON
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plan_runs import PlanRunRepository
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.schema import plans as plans_table
from tests import services
from tests.gcs_planner.distributed.plan_cluster import scale_settings

LEASE_S = 30.0


@dataclass
class Deployment:
    app: PlannerCelery
    client: redis.Redis
    plans: PlanRepository
    runs: PlanRunRepository
    sweep: PlanSweep

    def enqueue(self, plan_id: str) -> None:
        enqueue_plan(self.app, plan_id, limits_of(self.app.settings))

    def queue_length(self) -> int:
        names = self.app.names
        return int(self.client.llen(names.broker_key(names.plans_queue)))

    def create(self, plan_id: str) -> None:
        self.plans.create(plan_id, {"algorithm": "ipso"})

    def age(self, plan_id: str) -> None:
        """As if the plan had been queued a minute ago (older than the sweep's grace)."""
        statement = (
            plans_table.update()
            .where(plans_table.c.id == plan_id)
            .values(updated_at="2000-01-01T00:00:00.000+00:00")
        )
        with self.plans.db.connect() as conn:
            conn.execute(statement)

    def status(self, plan_id: str) -> JobStatus:
        record = self.plans.get(plan_id)
        assert record is not None
        return record.status


@pytest.fixture
def deployment(tmp_path: Path, database_url: str, redis_prefix: str) -> Iterator[Deployment]:
    settings = scale_settings(tmp_path, database_url, redis_prefix, plan_lease_s=LEASE_S)
    db = Database(settings.database)
    db.create_schema()
    app = make_celery(settings)
    client = redis.Redis.from_url(services.redis_url())
    plans, runs = PlanRepository(db), PlanRunRepository(db)
    events = RedisPlanEvents(client, app.names)
    holder: list[Deployment] = []
    sweep = PlanSweep(
        runs,
        client,
        app.names,
        enqueue=lambda plan_id: holder[0].enqueue(plan_id),
        publish_record=record_publisher(plans, events),
        interval_s=settings.sweep_interval_s,
    )
    holder.append(Deployment(app, client, plans, runs, sweep))
    yield holder[0]
    app.close()
    client.close()
    db.dispose()


def test_a_queued_plan_the_broker_lost_is_sent_again(deployment: Deployment) -> None:
    deployment.create("p1")
    deployment.enqueue("p1")
    deployment.age("p1")
    assert messages_in_broker(deployment.client, deployment.app.names, 0.0) == {"p1"}
    report = deployment.sweep.sweep_once()
    assert report.reenqueued == [] and deployment.queue_length() == 1  # still in the queue
    names = deployment.app.names
    deployment.client.delete(names.broker_key(names.plans_queue))  # Redis lost it
    report = deployment.sweep.sweep_once()
    assert report.reenqueued == ["p1"] and deployment.queue_length() == 1
    assert messages_in_broker(deployment.client, names, 0.0) == {"p1"}


def test_a_message_a_live_worker_holds_counts_one_a_dead_worker_held_does_not(
    deployment: Deployment,
) -> None:
    deployment.create("p1")
    deployment.enqueue("p1")
    deployment.age("p1")
    names = deployment.app.names
    with deployment.app.connection_for_read() as connection:
        queue = connection.SimpleQueue(names.plans_queue, no_ack=False)
        message = queue.get(timeout=10)  # a consumer holds it, as a worker about to start it
        try:
            assert deployment.queue_length() == 0
            assert messages_in_broker(deployment.client, names, time.time() - 60) == {"p1"}
            assert deployment.sweep.sweep_once().reenqueued == []
            # Delivered long ago and the plan never started: its worker died holding it.
            index = names.broker_key("unacked_index")
            [tag] = deployment.client.zrange(index, 0, -1)
            deployment.client.zadd(index, {tag: time.time() - 3600})
            assert deployment.sweep.sweep_once().reenqueued == ["p1"]
            assert deployment.queue_length() == 1
        finally:
            message.ack()
            queue.close()


def test_a_just_queued_plan_is_left_alone(deployment: Deployment) -> None:
    deployment.create("p1")  # not yet sent: within the grace period
    assert deployment.sweep.sweep_once().reenqueued == []
    assert deployment.queue_length() == 0


def test_a_dead_worker_s_plan_is_queued_again_then_fails_after_two_attempts(
    deployment: Deployment,
) -> None:
    deployment.create("p1")
    runs = deployment.runs
    for attempt in (1, 2):
        token = claim_plan(runs, lambda _: None, "p1", f"w@elsewhere/{attempt}", LEASE_S)
        assert token is not None
        assert runs.renew_lease("p1", token, -1.0).held  # its worker stops renewing
        report = deployment.sweep.sweep_once()
        if attempt == 1:
            assert report.requeued == ["p1"] and deployment.status("p1") == JobStatus.QUEUED
            assert deployment.queue_length() == 1
        else:
            assert report.ended == ["p1"]
    record = deployment.plans.get("p1")
    assert record is not None
    assert (record.status, record.error) == (JobStatus.FAILED, WORKER_DIED_REASON)
    stream = deployment.client.xrange(deployment.app.names.plan_stream("p1"))
    statuses = [entry[1][b"event"] for entry in stream]
    assert [b'"queued"' in event for event in statuses] == [True, False]
    assert b'"failed"' in statuses[-1]


def test_a_dead_worker_s_plan_asked_to_cancel_ends_cancelled(deployment: Deployment) -> None:
    deployment.create("p1")
    token = claim_plan(deployment.runs, lambda _: None, "p1", "w@elsewhere/1", LEASE_S)
    assert token is not None
    assert deployment.plans.request_cancel("p1")
    assert deployment.runs.renew_lease("p1", token, -1.0).held
    assert deployment.sweep.sweep_once().ended == ["p1"]
    assert deployment.status("p1") == JobStatus.CANCELLED
    assert deployment.queue_length() == 0


def test_one_sweep_runs_at_a_time(deployment: Deployment) -> None:
    names = deployment.app.names
    assert deployment.client.set(names.sweep_lock, "another-replica", px=10_000)
    assert deployment.sweep.sweep_locked() is None
    deployment.client.delete(names.sweep_lock)
    assert deployment.sweep.sweep_locked() is not None
    assert not deployment.client.exists(names.sweep_lock)  # released after the sweep
