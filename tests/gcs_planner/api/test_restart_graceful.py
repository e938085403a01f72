"""A graceful stop mid-plan (the app's lifespan ends) and a start on the same database."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.storage.plans import INTERRUPTED_REASON
from tests.gcs_planner.api.support import make_settings, plan_body, wait_until
from tests.gcs_planner.jobs import fake_jobs


def test_a_stop_mid_plan_then_a_start_on_the_same_database(tmp_path: Path) -> None:
    settings = make_settings(tmp_path)
    with TestClient(create_app(settings, job=fake_jobs.stepping_job)) as client:
        done_id = client.post("/v1/plans", json=plan_body(iterations=3, seed=0)).json()["id"]
        finished = wait_until(
            lambda: client.get(f"/v1/plans/{done_id}").json(), lambda b: b["status"] == "feasible"
        )
        long_id = client.post("/v1/plans", json=plan_body(iterations=5000, seed=20)).json()["id"]
        queued_id = client.post("/v1/plans", json=plan_body(iterations=2, seed=0)).json()["id"]
        wait_until(
            lambda: client.get(f"/v1/plans/{long_id}").json(),
            lambda b: b["progress"]["iteration"] >= 2,
        )
    with TestClient(create_app(settings, job=fake_jobs.stepping_job)) as client:
        assert client.get(f"/v1/plans/{done_id}").json() == finished
        assert client.get(f"/v1/plans/{done_id}/plot.png").content.startswith(b"\x89PNG")
        interrupted = client.get(f"/v1/plans/{long_id}").json()
        assert (interrupted["status"], interrupted["error"]) == ("failed", INTERRUPTED_REASON)
        requeued = wait_until(
            lambda: client.get(f"/v1/plans/{queued_id}").json(),
            lambda b: b["status"] == "feasible",
        )
        assert requeued["progress"] == {"iteration": 2, "of": 2, "best_cost": 500.0}
