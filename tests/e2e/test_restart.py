"""Crash and restart: `gcs-planner serve` is killed (SIGKILL, workers and all) mid-plan and
started again on the same database. Finished plans are intact, the interrupted plan is `failed`
with the reason, and the plan that was still queued runs after the restart."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from gcs_planner.storage.plans import INTERRUPTED_REASON
from tests.e2e.support import poll, wait_ready
from tests.gcs_planner.api.support import free_tcp_port, plan_body

pytestmark = pytest.mark.e2e
FINAL = {"feasible", "infeasible", "failed", "cancelled"}
REPO = Path(__file__).resolve().parents[2]


@contextmanager
def serve(db: Path) -> Iterator[tuple[subprocess.Popen[bytes], httpx.Client]]:
    """`gcs-planner serve` in its own process group on a free port; killed hard at the end."""
    port = free_tcp_port()
    env = {**os.environ, "GCS_PLANNER_MAX_ITERATIONS": "200000", "GCS_PLANNER_MAX_PARTICLES": "200"}
    command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(port), "--db", str(db)]
    process = subprocess.Popen(
        [*command, "--workers", "1", "--log-level", "warning"],
        cwd=REPO,
        env=env,
        start_new_session=True,
    )
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10.0) as client:
            deadline = time.monotonic() + 60
            while True:
                try:
                    wait_ready(client)
                    break
                except httpx.TransportError:
                    if time.monotonic() > deadline or process.poll() is not None:
                        raise
                    time.sleep(0.1)
            yield process, client
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)


def test_a_crash_mid_plan_keeps_finished_plans_and_marks_the_interrupted_one(
    tmp_path: Path,
) -> None:
    db = tmp_path / "service.sqlite3"
    with serve(db) as (process, client):
        done_id = client.post("/v1/plans", json=plan_body()).json()["id"]
        finished = poll(client, f"/v1/plans/{done_id}", FINAL)
        long_body = plan_body(particles=200, iterations=200_000, nodes=10)
        long_id = client.post("/v1/plans", json=long_body).json()["id"]
        queued_id = client.post("/v1/plans", json=plan_body()).json()["id"]
        deadline = time.monotonic() + 60
        while client.get(f"/v1/plans/{long_id}").json()["progress"]["iteration"] < 1:
            assert time.monotonic() < deadline, "the long plan never started"
            time.sleep(0.05)
        assert client.get(f"/v1/plans/{queued_id}").json()["status"] == "queued"
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)

    with serve(db) as (_, client):
        assert client.get(f"/v1/plans/{done_id}").json() == finished
        interrupted = client.get(f"/v1/plans/{long_id}").json()
        assert interrupted["status"] == "failed"
        assert interrupted["error"] == INTERRUPTED_REASON
        assert interrupted["progress"]["iteration"] >= 1
        requeued = poll(client, f"/v1/plans/{queued_id}", FINAL)
        assert requeued["status"] == finished["status"]
        listed = {item["id"] for item in client.get("/v1/plans").json()["items"]}
        assert {done_id, long_id, queued_id} <= listed
