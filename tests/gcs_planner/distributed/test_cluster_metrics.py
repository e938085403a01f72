"""Cluster-wide metrics of scale-out mode on the real Redis: what workers, the vehicles process and
replicas count reads back, on every replica's `GET /metrics`, under the names, types and labels of
embedded mode; each plan counts once, however often it was delivered or taken over; a Redis that
does not answer fails neither a plan nor a scrape."""

from __future__ import annotations

import logging
import socket
import subprocess
import sys
import uuid
from collections.abc import Iterator
from dataclasses import dataclass

import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families

from gcs_planner.api.main import create_app
from gcs_planner.api.metrics import (
    LocalOutcomes,
    MeteredPlanRepository,
    MeteredUploadRepository,
    ServiceMetrics,
)
from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.distributed.celery_app import make_celery
from gcs_planner.distributed.cluster_metrics import (
    ClusterMetrics,
    MeteredPlanRunRepository,
)
from gcs_planner.distributed.events import redis_client
from gcs_planner.distributed.names import Names
from gcs_planner.distributed.plan_queue import limits_of
from gcs_planner.distributed.plan_tasks import claim_plan, enqueue_plan
from gcs_planner.distributed.sweep import UNACKED
from gcs_planner.distributed.worker_process import ProcessResources
from gcs_planner.distributed.worker_run import FinishedRun, store_final
from gcs_planner.jobs.pool import CANCELLED_REASON
from gcs_planner.jobs.status import JobStatus
from gcs_planner.jobs.worker import JobOutcome
from gcs_planner.storage.db import Database
from gcs_planner.storage.uploads import UploadOutcome
from mission.formats.waypoints import write_waypoints
from mission.items import Frame, MissionItem, renumber
from mission.mock import MockAutopilot
from tests import services
from tests.gcs_planner.api.support import free_tcp_port, plan_body
from tests.gcs_planner.distributed.plan_cluster import (
    Plans,
    WorkerProcess,
    scale_settings,
    wait_for,
)
from tests.gcs_planner.distributed.vehicles_support import VehiclesCommand

CLUSTER_METRICS = (
    "gcs_planner_plan_duration_seconds",
    "gcs_planner_plan_outcomes",
    "gcs_planner_upload_outcomes",
)
Sample = tuple[str, tuple[tuple[str, str], ...], float]


def families(text: str) -> dict[str, tuple[str, set[Sample]]]:
    """The cluster metrics of a text exposition: name -> (type, samples without `_created`)."""
    found = {}
    for family in text_string_to_metric_families(text):
        if family.name in CLUSTER_METRICS:
            samples = {
                (s.name, tuple(sorted(s.labels.items())), s.value)
                for s in family.samples
                if not s.name.endswith("_created")
            }
            found[family.name] = (family.type, samples)
    return found


def value(text: str, name: str, **labels: str) -> float:
    """One sample of the exposition; 0 when absent."""
    for family in text_string_to_metric_families(text):
        for sample in family.samples:
            if sample.name == name and sample.labels == labels:
                return float(sample.value)
    return 0.0


def outcomes(text: str, status: str, algorithm: str = "ipso") -> float:
    return value(text, "gcs_planner_plan_outcomes_total", algorithm=algorithm, status=status)


def runs_timed(text: str, algorithm: str = "ipso") -> float:
    return value(text, "gcs_planner_plan_duration_seconds_count", algorithm=algorithm)


def cluster(prefix: str) -> ClusterMetrics:
    return ClusterMetrics(redis_client(services.redis_url()), Names(prefix))


# recorder and collector ------------------------------------------------------------------------

OBSERVED = [  # (algorithm, status, seconds): exact binary fractions, so sums agree to the bit
    ("ipso", JobStatus.FEASIBLE, 0.25),
    ("ipso", JobStatus.FEASIBLE, 0.5),  # on a bound: counted in that bucket, as Prometheus does
    ("ipso", JobStatus.INFEASIBLE, 45.5),
    ("pso", JobStatus.FAILED, 3.0),
    ("pso", JobStatus.CANCELLED, 2000.0),  # above the last bound: only in +Inf
]
UPLOADS = [("uav", "verified"), ("uav", "verified"), ("uav", "timed_out"), ('copter "2"', "failed")]


def test_the_collector_reads_back_what_embedded_mode_would_show(redis_prefix: str) -> None:
    recorder = cluster(redis_prefix)
    embedded = ServiceMetrics()
    local = embedded.outcomes
    assert isinstance(local, LocalOutcomes)
    for algorithm, status, seconds in OBSERVED:
        assert recorder.record_plan(algorithm, status, seconds)
        local.plan_duration.labels(algorithm).observe(seconds)
        local.plan_outcomes.labels(algorithm, status.value).inc()
    assert recorder.record_plan("ipso", JobStatus.CANCELLED, None)  # ended before it ran
    local.plan_outcomes.labels("ipso", "cancelled").inc()
    for vehicle, outcome in UPLOADS:
        recorder.upload_finished(vehicle, outcome)
        local.upload_finished(vehicle, outcome)

    replica = ServiceMetrics(cluster(redis_prefix))  # another process reading the same hashes
    try:
        text = replica.render({"queued": 0, "running": 0}, [("uav", True)]).decode()
    finally:
        replica.close()
        recorder.close()
    assert families(text) == families(embedded.render({}, []).decode())
    assert families(text)["gcs_planner_plan_duration_seconds"][0] == "histogram"
    assert families(text)["gcs_planner_plan_outcomes"][0] == "counter"
    assert outcomes(text, "feasible") == 2 and outcomes(text, "cancelled") == 1
    assert runs_timed(text) == 3  # the cancelled plan never ran: no duration
    le = "gcs_planner_plan_duration_seconds_bucket"
    assert value(text, le, algorithm="ipso", le="0.5") == 2
    assert value(text, le, algorithm="pso", le="1800.0") == 1
    assert value(text, le, algorithm="pso", le="+Inf") == 2
    assert value(text, "gcs_planner_upload_outcomes_total", vehicle="uav", outcome="verified") == 2
    assert 'gcs_planner_vehicle_link_up{vehicle="uav"} 1.0' in text  # the replica's own too


def test_a_redis_that_does_not_answer_fails_neither_a_plan_nor_a_scrape(
    caplog: pytest.LogCaptureFixture,
) -> None:
    unreachable = redis_client(f"redis://127.0.0.1:{free_tcp_port()}/0")
    recorder = ClusterMetrics(unreachable, Names("nobody-listens"))
    with caplog.at_level(logging.WARNING, "gcs_planner.distributed.cluster_metrics"):
        assert recorder.record_plan("ipso", JobStatus.FEASIBLE, 1.0) is False
        recorder.upload_finished("uav", "verified")
        text = ServiceMetrics(recorder).render({"queued": 1}, []).decode()
    assert 'gcs_planner_plan_queue_depth{status="queued"} 1.0' in text
    assert families(text) == {
        name: (kind, set())
        for name, kind in zip(CLUSTER_METRICS, ("histogram", "counter", "counter"), strict=True)
    }
    assert len([r for r in caplog.records if "not" in r.getMessage()]) == 3


def test_repositories_count_each_final_status_once(database_url: str, redis_prefix: str) -> None:
    """What the vehicles process (re-plans, uploads) and a replica (cancel) count with."""
    db = Database(database_url)
    recorder = cluster(redis_prefix)
    try:
        db.create_schema()
        plans = MeteredPlanRepository(db, recorder)
        uploads = MeteredUploadRepository(db, recorder)
        runs = MeteredPlanRunRepository(db, recorder)
        plans.create("replan-1", plan_body(algorithm="pso"))
        assert plans.mark_running("replan-1")
        assert plans.finish("replan-1", JobStatus.FEASIBLE, {}, None, {})
        assert not plans.finish("replan-1", JobStatus.FAILED, error="late")  # guarded: no count
        plans.create("queued-1", plan_body())
        assert runs.end_queued("queued-1", JobStatus.CANCELLED, CANCELLED_REASON)
        assert not runs.end_queued("queued-1", JobStatus.CANCELLED, CANCELLED_REASON)
        uploads.create("upload-1", "replan-1", "uav")
        uploads.finish("upload-1", UploadOutcome(verified=False, timed_out=True, error="silent"))
        text = ServiceMetrics(recorder).render({}, []).decode()
    finally:
        recorder.close()
        db.dispose()
    assert outcomes(text, "feasible", "pso") == 1 and outcomes(text, "failed", "pso") == 0
    assert runs_timed(text, "pso") == 1
    assert outcomes(text, "cancelled") == 1 and runs_timed(text) == 0
    assert value(text, "gcs_planner_upload_outcomes_total", vehicle="uav", outcome="timed_out") == 1


# a deployment: a worker, two replicas, the vehicles process -----------------------------------


@dataclass
class Deployment:
    settings: Settings
    replicas: tuple[TestClient, TestClient]
    plans: Plans
    mock: MockAutopilot

    def scrapes(self) -> tuple[str, str]:
        first, second = (replica.get("/metrics") for replica in self.replicas)
        assert first.status_code == second.status_code == 200
        return first.text, second.text


@pytest.fixture(scope="module")
def deployment(
    postgres_session: str, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Deployment]:
    reason = services.redis_unreachable_reason()
    if reason is not None:
        if services.services_required():
            pytest.fail(f"{reason} ({services.REQUIRE_ENV}=1: services must be up)")
        pytest.skip(reason)
    folder = tmp_path_factory.mktemp("cluster-metrics")
    prefix = services.new_redis_prefix()
    try:
        with MockAutopilot("udpin:127.0.0.1:0") as mock:
            vehicles = [VehicleConfig(name="uav", url=mock.connect_url)]
            settings = scale_settings(
                folder,
                services.create_database(postgres_session),
                prefix,
                vehicles=vehicles,
                upload_timeout_s=2.0,
            )
            plans = Plans(settings)
            plans.db.create_schema()  # before the processes would race to do it
            worker = WorkerProcess(settings)
            process = VehiclesCommand(settings, folder / "vehicles.log")
            try:
                worker.wait_ready()
                process.start()
                with (
                    TestClient(create_app(settings)) as one,
                    TestClient(create_app(settings)) as two,
                ):
                    yield Deployment(settings, (one, two), plans, mock)
            finally:
                process.stop()
                worker.close()
                plans.close()
    finally:
        services.delete_redis_keys(prefix)


def test_a_plan_run_by_a_worker_counts_once_on_both_replicas(deployment: Deployment) -> None:
    before = deployment.scrapes()[0]
    response = deployment.replicas[0].post("/v1/plans", json=plan_body(seed=7))
    assert response.status_code == 202, response.text
    assert deployment.plans.wait_final(response.json()["id"]).status == "feasible"
    wait_for(
        deployment.scrapes,
        lambda texts: outcomes(texts[1], "feasible") > outcomes(before, "feasible"),
    )
    for text in deployment.scrapes():
        assert outcomes(text, "feasible") == outcomes(before, "feasible") + 1
        assert runs_timed(text) == runs_timed(before) + 1
    first, second = deployment.scrapes()
    assert families(first) == families(second)  # every replica: the same cluster-wide totals


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait(30)
    return child.pid


def test_a_plan_delivered_twice_and_taken_over_counts_once(deployment: Deployment) -> None:
    settings, plans = deployment.settings, deployment.plans
    before = deployment.scrapes()[0]
    plan_id = uuid.uuid4().hex
    plans.plans.create(plan_id, plan_body(seed=8))
    dead = f"gcs-planner-gone@{socket.gethostname()}/{_dead_pid()}"  # a killed pool process
    stale = claim_plan(plans.runs, lambda _: None, plan_id, dead, 600.0)
    assert stale is not None
    app = make_celery(settings)
    try:
        for _ in range(2):  # a re-delivery, and a duplicate as the sweep may send
            enqueue_plan(app, plan_id, limits_of(settings))
    finally:
        app.close()
    assert plans.wait_final(plan_id).status == "feasible"
    state = plans.runs.state(plan_id)
    assert state is not None and state.attempts == 2  # taken over from the dead run

    names = Names(settings.redis_prefix)
    broker = redis_client(services.redis_url())
    try:
        wait_for(  # both messages handled: the second one dropped
            lambda: (
                broker.llen(names.broker_key(names.plans_queue)),
                broker.hlen(names.broker_key(UNACKED)),
            ),
            lambda lengths: lengths == (0, 0),
        )
    finally:
        broker.close()
    resources = ProcessResources(settings).get()
    try:  # the dead run, back to store its result late: refused, so not counted
        late = FinishedRun(plan_id, stale, "ipso", 0.0)
        assert not store_final(resources, late, JobOutcome(status=JobStatus.FEASIBLE))
    finally:
        resources.db.dispose()
        resources.redis.close()
    for text in deployment.scrapes():
        assert outcomes(text, "feasible") == outcomes(before, "feasible") + 1
        assert runs_timed(text) == runs_timed(before) + 1


def test_a_plan_cancelled_while_queued_counts_on_both_replicas(deployment: Deployment) -> None:
    before = deployment.scrapes()[1]
    plan_id = uuid.uuid4().hex
    deployment.plans.plans.create(plan_id, plan_body())  # stored, not sent: it stays queued
    response = deployment.replicas[0].delete(f"/v1/plans/{plan_id}")
    assert response.status_code == 202 and response.json()["status"] == "cancelled"
    for text in deployment.scrapes():
        assert outcomes(text, "cancelled") == outcomes(before, "cancelled") + 1
        assert runs_timed(text) == runs_timed(before)  # it never ran


def _stored_mission_plan(deployment: Deployment) -> str:
    sim = deployment.mock.vehicle.sim.body
    items = renumber(
        [
            MissionItem.home(sim.lat_deg, sim.lon_deg, 584.0),
            MissionItem.takeoff(sim.lat_deg, sim.lon_deg, 30.0, Frame.GLOBAL_RELATIVE_ALT),
            MissionItem.waypoint(sim.lat_deg + 0.001, sim.lon_deg, 30.0, Frame.GLOBAL_RELATIVE_ALT),
            MissionItem.return_to_launch(),
        ]
    )
    plans = deployment.plans.plans
    plan_id = uuid.uuid4().hex
    plans.create(plan_id, plan_body())
    plans.mark_running(plan_id)
    assert plans.finish(
        plan_id,
        JobStatus.FEASIBLE,
        {},
        None,
        {"mission.waypoints": write_waypoints(items).encode()},
    )
    return plan_id


def test_an_upload_finished_by_the_vehicles_process_counts(deployment: Deployment) -> None:
    one, two = deployment.replicas
    wait_for(lambda: one.get("/v1/vehicles/uav").json(), lambda b: b["state"]["connected"])
    plan_id = _stored_mission_plan(deployment)
    response = two.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "uav"})
    assert response.status_code == 202, response.text
    upload = wait_for(
        lambda: one.get(f"/v1/uploads/{response.json()['id']}").json(),
        lambda body: body["status"] in ("verified", "failed"),
    )
    assert upload["status"] == "verified", upload
    verified = "gcs_planner_upload_outcomes_total"
    wait_for(
        deployment.scrapes,
        lambda texts: value(texts[0], verified, vehicle="uav", outcome="verified") >= 1,
    )
    for text in deployment.scrapes():
        assert value(text, verified, vehicle="uav", outcome="verified") == 1
