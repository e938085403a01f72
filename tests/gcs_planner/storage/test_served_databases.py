"""A real `gcs-planner serve` process on each database (`GCS_PLANNER_DATABASE_URL`): it migrates
on start, its spawned plan worker reads the stored terrain from the same database, and after a
restart the terrain, the plan and the audit trail are still there."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import numpy as np
import pytest

from gcs_planner.api.roles import hash_token
from gcs_planner.storage import migrate
from gcs_planner.storage.db import Database
from tests.e2e.support import wait_ready
from tests.gcs_planner.api.support import free_tcp_port, plan_body, scenario, wait_until

REPO = Path(__file__).resolve().parents[3]
PLANNER_TOKEN = "planner-secret"
START_S = 60.0


@contextmanager
def served(database_url: str, folder: Path) -> Iterator[httpx.Client]:
    port = free_tcp_port()
    tokens = folder / "tokens.json"
    entry = {"name": "pat", "sha256": hash_token(PLANNER_TOKEN), "roles": ["planner", "operator"]}
    tokens.write_text(json.dumps({"tokens": [entry]}))
    env = {
        **os.environ,
        "GCS_PLANNER_DATABASE_URL": database_url,
        "GCS_PLANNER_TOKENS_FILE": str(tokens),
    }
    command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(port)]
    options = ["--data-dir", str(folder), "--workers", "1", "--log-level", "warning"]
    process = subprocess.Popen(
        [*command, *options], cwd=REPO, env=env, stdout=subprocess.PIPE, start_new_session=True
    )
    headers = {"Authorization": f"Bearer {PLANNER_TOKEN}"}
    try:
        with httpx.Client(
            base_url=f"http://127.0.0.1:{port}", timeout=10.0, headers=headers
        ) as client:
            deadline = time.monotonic() + START_S
            while True:
                try:
                    wait_ready(client)
                    break
                except httpx.TransportError:
                    if time.monotonic() > deadline or process.poll() is not None:
                        raise
                    time.sleep(0.1)
            yield client
    finally:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=30)
        assert process.stdout is not None
        banner = process.stdout.read().decode()
        assert "secret" not in banner  # a PostgreSQL password would never be printed either
        process.stdout.close()


def ramp_npy() -> bytes:
    buffer = io.BytesIO()
    rows, cols = np.mgrid[0:40, 0:40]
    np.save(buffer, 100.0 + 0.5 * rows + 0.25 * cols)
    return buffer.getvalue()


@pytest.mark.e2e
def test_a_served_database_keeps_terrain_plan_and_audit_across_a_restart(
    database_url: str, tmp_path: Path
) -> None:
    with served(database_url, tmp_path) as client:
        terrain = client.post(
            "/v1/terrains",
            files={"file": ("ramp.npy", ramp_npy())},
            data={"cell_size_m": "25"},
        )
        assert terrain.status_code == 201, terrain.text
        terrain_id = terrain.json()["id"]
        body = plan_body(scenario=scenario({"id": terrain_id}))
        created = client.post("/v1/plans", json=body)
        assert created.status_code == 202, created.text
        plan_id = created.json()["id"]
        final = wait_until(
            lambda: client.get(f"/v1/plans/{plan_id}").json(),
            lambda plan: plan["status"] not in ("queued", "running"),
        )
        assert final["status"] == "feasible", final
        assert client.get("/v1/audit").json()["total"] == 2
        assert "gcs_planner_plan_outcomes_total" in client.get("/metrics").text
    assert migrate.current_revision(Database(database_url)) == migrate.head_revision()
    with served(database_url, tmp_path) as client:
        again = client.get(f"/v1/plans/{plan_id}").json()
        assert again["status"] == "feasible" and again["report"] == final["report"]
        assert client.get(f"/v1/terrains/{terrain_id}").status_code == 200
        trail = client.get("/v1/audit").json()
        assert trail["total"] == 2
        assert [row["action"] for row in trail["items"]] == ["plan.create", "terrain.create"]
        assert {row["actor"] for row in trail["items"]} == {"pat"}
