"""A graceful stop mid-plan (the app's lifespan ends) and a start on the same database, with the
real plan job in the worker."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.storage.plans import INTERRUPTED_REASON
from tests.gcs_planner.api.support import long_plan_body, make_settings, plan_body, wait_until


def test_a_stop_mid_plan_then_a_start_on_the_same_database(tmp_path: Path) -> None:
    settings = make_settings(tmp_path, max_particles=2000, max_iterations=2000)
    with TestClient(create_app(settings)) as client:
        done_id = client.post("/v1/plans", json=plan_body()).json()["id"]
        finished = wait_until(
            lambda: client.get(f"/v1/plans/{done_id}").json(), lambda b: b["status"] == "feasible"
        )
        long_id = client.post("/v1/plans", json=long_plan_body()).json()["id"]
        queued_id = client.post("/v1/plans", json=plan_body()).json()["id"]
        wait_until(
            lambda: client.get(f"/v1/plans/{long_id}").json(),
            lambda b: b["status"] == "running" and b["progress"]["iteration"] >= 2,
        )
        assert client.get(f"/v1/plans/{queued_id}").json()["status"] == "queued"
    with TestClient(create_app(settings)) as client:
        assert client.get(f"/v1/plans/{done_id}").json() == finished
        assert client.get(f"/v1/plans/{done_id}/plot.png").content.startswith(b"\x89PNG")
        interrupted = client.get(f"/v1/plans/{long_id}").json()
        assert (interrupted["status"], interrupted["error"]) == ("failed", INTERRUPTED_REASON)
        assert interrupted["progress"]["iteration"] >= 2
        requeued = wait_until(
            lambda: client.get(f"/v1/plans/{queued_id}").json(),
            lambda b: b["status"] == "feasible",
        )
        # the same request and seed as the finished plan: the planner repeats its result
        assert requeued["progress"] == finished["progress"]
        assert requeued["progress"]["iteration"] == requeued["progress"]["of"] == 10
        assert requeued["report"]["cost"] == finished["report"]["cost"]
        assert sorted(requeued["exports"]) == sorted(finished["exports"])
