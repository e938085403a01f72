"""The service through a process fault: its worker (running the real plan job) and the stdlib's
resource tracker are killed with SIGKILL. `/readyz` says not ready until a new worker is up, and
plans posted before, during and after the fault all finish; none is left queued."""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.api.service import Service
from tests.gcs_planner.api.support import make_settings, plan_body
from tests.gcs_planner.jobs.procs import (
    children_of,
    is_resource_tracker,
    still_running_after,
    wait_for,
)

FINAL = {"feasible", "infeasible", "failed", "cancelled"}


def readiness(client: TestClient) -> tuple[int, Any]:
    response = client.get("/readyz")
    return response.status_code, response.json()


def post_plan(client: TestClient) -> str:
    response = client.post("/v1/plans", json=plan_body())
    assert response.status_code == 202, response.text
    return str(response.json()["id"])


def final_status(client: TestClient, plan_id: str) -> str:
    body = wait_for(
        lambda: client.get(f"/v1/plans/{plan_id}").json(), lambda b: b["status"] in FINAL
    )
    return str(body["status"])


@pytest.mark.filterwarnings("ignore:resource_tracker. process died unexpectedly")
def test_the_service_recovers_from_a_killed_worker_and_resource_tracker(tmp_path: Path) -> None:
    app = create_app(make_settings(tmp_path))
    service: Service = app.state.service
    with TestClient(app) as client:
        wait_for(lambda: readiness(client)[0], lambda code: code == 200)
        before = post_plan(client)
        assert final_status(client, before) == "feasible"

        worker = service.pool.worker_states()[0].pid
        assert worker is not None
        trackers = [pid for pid in children_of(os.getpid()) if is_resource_tracker(pid)]
        for pid in [*trackers, worker]:
            os.kill(pid, signal.SIGKILL)
        assert still_running_after([*trackers, worker], timeout_s=10.0) == set()

        code, body = wait_for(lambda: readiness(client), lambda answer: answer[0] != 200)
        assert code == 503 and body == {"status": "not ready", "database": True, "workers": False}
        during = post_plan(client)
        wait_for(lambda: readiness(client)[0], lambda code: code == 200)
        assert service.pool.worker_states()[0].pid not in (None, worker)
        after = [post_plan(client) for _ in range(3)]
        assert [final_status(client, plan_id) for plan_id in (during, *after)] == ["feasible"] * 4
        listed = client.get("/v1/plans").json()["items"]
        assert {item["status"] for item in listed} == {"feasible"}
