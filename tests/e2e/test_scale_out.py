"""Scale-out end to end (plans), real processes on loopback: 2 API replicas (`gcs-planner serve`
with a broker URL and a PostgreSQL database), 2 `gcs-planner worker`s, the real Redis and
PostgreSQL. 60 small plans posted alternately to both replicas all end exactly once, while: a
worker is killed (-9) mid-plan, whose plan then ends on the other; the broker's queue is flushed;
one replica is stopped, and its SSE client resumes on the other with `Last-Event-ID`; then
PostgreSQL goes down (/readyz says 503) and comes back (ready again by itself, plans still run)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import redis

from gcs_planner.distributed.events import event_key
from gcs_planner.distributed.names import Names
from tests import services
from tests.gcs_planner.api.support import free_tcp_port, plan_body, scenario, tiny_grid
from tests.gcs_planner.distributed.plan_cluster import (
    FINAL,
    Plans,
    WorkerProcess,
    long_body,
    scale_settings,
)
from tests.gcs_planner.distributed.plan_cluster import wait_for as wait_until

# serial: it stops the PostgreSQL server, so no other test may run meanwhile (Makefile).
pytestmark = [pytest.mark.e2e, pytest.mark.serial]
REPO = Path(__file__).resolve().parents[2]
PLANS = 60
START_TIMEOUT_S = 60.0
WAIT_S = 120.0
Event = tuple[str, str, dict[str, Any]]  # (id, name, data)


def cluster_env(tmp_path: Path, database_url: str, redis_prefix: str) -> dict[str, str]:
    env = {key: value for key, value in os.environ.items() if not key.startswith("GCS_PLANNER_")}
    env.update(
        GCS_PLANNER_BROKER_URL=services.redis_url(),
        GCS_PLANNER_REDIS_PREFIX=redis_prefix,
        GCS_PLANNER_DATABASE_URL=database_url,
        GCS_PLANNER_DATA_DIR=str(tmp_path),
        GCS_PLANNER_PLAN_LEASE_S="4",
        GCS_PLANNER_SWEEP_INTERVAL_S="1",
        GCS_PLANNER_WORKER_NICENESS="0",
        GCS_PLANNER_MAX_CONCURRENT_JOBS="200",
        GCS_PLANNER_MAX_ITERATIONS="100000",
    )
    return env


class Replica:
    """`gcs-planner serve` on a free port, in its own process group."""

    def __init__(self, env: dict[str, str]) -> None:
        self.port = free_tcp_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(self.port)]
        self.process = subprocess.Popen(
            [*command, "--log-level", "warning"], cwd=REPO, env=env, start_new_session=True
        )
        self.client = httpx.Client(base_url=self.base_url, timeout=30.0)

    def ready(self) -> bool:
        try:
            return self.client.get("/readyz", timeout=5.0).status_code == 200
        except httpx.HTTPError:
            return False

    def wait_ready(self) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self.ready():
            assert self.process.poll() is None, "the replica exited"
            assert time.monotonic() < deadline, "the replica never got ready"
            time.sleep(0.1)

    def post(self, body: dict[str, Any]) -> str:
        response = self.client.post("/v1/plans", json=body)
        assert response.status_code == 202, response.text
        return str(response.json()["id"])

    def stop(self) -> None:
        """SIGTERM: a normal stop (open event streams are closed after the grace period)."""
        self.process.send_signal(signal.SIGTERM)
        self.process.wait(30)

    def close(self) -> None:
        self.client.close()
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(30)


class Follower(threading.Thread):
    """An SSE client of one plan: on the first replica, then, when that stream breaks off
    before the end, on the next one with `Last-Event-ID`."""

    def __init__(self, base_urls: list[str], plan_id: str) -> None:
        super().__init__(daemon=True)
        self.base_urls, self.plan_id = base_urls, plan_id
        self.events: list[tuple[str, Event]] = []  # (replica, event)
        self.started_streaming = threading.Event()

    def run(self) -> None:
        for base_url in self.base_urls:
            try:
                if self._follow(base_url):
                    return
            except httpx.HTTPError:
                continue  # the replica went away mid-stream: the next one

    def _follow(self, base_url: str) -> bool:
        last_id = self.events[-1][1][0] if self.events else None
        headers = {"Last-Event-ID": last_id} if last_id else {}
        timeout = httpx.Timeout(30.0, read=WAIT_S)
        path = f"/v1/plans/{self.plan_id}/events"
        with (
            httpx.Client(base_url=base_url, timeout=timeout) as client,
            client.stream("GET", path, headers=headers) as response,
        ):
            fields: dict[str, str] = {}
            for line in response.iter_lines():
                if line:
                    name, _, value = line.partition(": ")
                    fields[name] = value
                    continue
                if "data" in fields:
                    data = json.loads(fields["data"])
                    event = (fields.get("id", ""), fields.get("event", ""), data)
                    self.events.append((base_url, event))
                    self.started_streaming.set()
                    if event[1] == "done":
                        return True
                fields = {}
        return False


@contextlib.contextmanager
def running(items: list[Any]) -> Iterator[None]:
    try:
        yield
    finally:
        for item in items:
            item.close()


def pg_cluster(action: str) -> None:
    version = sorted(path.name for path in Path("/etc/postgresql").iterdir())[-1]
    subprocess.run(
        ["pg_ctlcluster", "--skip-systemctl-redirect", version, "main", action],
        check=True,
        timeout=120,
        capture_output=True,
    )


def final_events(client: redis.Redis, names: Names, plan_id: str) -> int:
    entries = client.xrange(names.plan_stream(plan_id))
    statuses = [json.loads(fields[b"event"])["status"] for _, fields in entries]
    return sum(status in FINAL for status in statuses)


def small_body(seed: int) -> dict[str, Any]:
    return plan_body(scenario=scenario(tiny_grid()), particles=10, iterations=5, nodes=3, seed=seed)


def test_plans_survive_a_killed_worker_a_flushed_queue_a_stopped_replica_and_a_db_restart(
    tmp_path: Path, postgres_session: str, redis_prefix: str
) -> None:
    if shutil.which("pg_ctlcluster") is None or not Path("/etc/postgresql").is_dir():
        reason = "PostgreSQL is not managed by pg_ctlcluster here: it cannot be restarted"
        if services.services_required():
            pytest.fail(reason)
        pytest.skip(reason)
    database_url = services.create_database(postgres_session)
    env = cluster_env(tmp_path, database_url, redis_prefix)
    names = Names(redis_prefix)
    settings = scale_settings(
        tmp_path, database_url, redis_prefix, plan_lease_s=4.0, sweep_interval_s=1.0
    )
    plans_table = Plans(settings)
    admin = redis.Redis.from_url(services.redis_url())
    workers = [WorkerProcess(settings, concurrency=2) for _ in range(2)]
    replicas = [Replica(env), Replica(env)]
    with running([*workers, *replicas, plans_table]):
        for process in (*workers, *replicas):
            process.wait_ready()
        first, second = replicas

        # A longer plan, followed over SSE on the first replica; its worker is killed mid-plan.
        long_id = first.post(long_body(iterations=9_000))
        follower = Follower([first.base_url, second.base_url], long_id)
        follower.start()
        running_on = plans_table.wait_running(long_id)
        state = plans_table.runs.state(running_on.id)
        assert state is not None and state.worker is not None
        [victim] = [w for w in workers if state.worker.startswith(w.node + "/")]
        [survivor] = [w for w in workers if w is not victim]
        victim.kill()

        # 60 small plans, alternately to both replicas; then the broker loses its queue.
        ids = [replicas[index % 2].post(small_body(index)) for index in range(PLANS)]
        admin.delete(names.broker_key(names.plans_queue))

        # The first replica stops: its SSE client goes on on the second one.
        assert follower.started_streaming.wait(WAIT_S)
        first.stop()
        for plan_id in [long_id, *ids]:
            record = plans_table.wait_final(plan_id, timeout_s=WAIT_S)
            assert record.status == "feasible", (plan_id, record.error)
        follower.join(WAIT_S)
        assert not follower.is_alive()

        # PostgreSQL goes down and comes back: /readyz follows, plans run again.
        pg_cluster("stop")
        try:
            wait_until(second.ready, lambda up: not up, timeout_s=30.0)
            assert second.client.get("/readyz").json()["database"] is False
        finally:
            pg_cluster("start")
        wait_until(second.ready, bool, timeout_s=60.0)
        after = [second.post(small_body(100 + index)) for index in range(3)]
        for plan_id in after:
            assert plans_table.wait_final(plan_id, timeout_s=WAIT_S).status == "feasible"

        # Exactly one final result and one final event per plan.
        for plan_id in [long_id, *ids, *after]:
            assert final_events(admin, names, plan_id) == 1, plan_id
        long_state = plans_table.runs.state(long_id)
        assert long_state is not None and long_state.worker is not None
        assert long_state.worker.startswith(survivor.node + "/") and long_state.attempts == 2
        listed = second.client.get("/v1/plans", params={"limit": 100}).json()
        assert listed["total"] == PLANS + 4

    # The SSE client: events from both replicas, each once and in order, ending with `done`.
    where = [replica for replica, _ in follower.events]
    events = [event for _, event in follower.events]
    assert first.base_url in where and second.base_url in where
    assert [name for _, name, _ in events].count("done") == 1 and events[-1][1] == "done"
    keys = [event_key(event_id) for event_id, _, _ in events]
    assert None not in keys and len(set(keys)) == len(keys)
    assert keys == sorted(keys, key=lambda key: key or (0, 0))
    admin.close()
