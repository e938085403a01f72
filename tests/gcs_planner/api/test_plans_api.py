"""The plans API over the in-process test client, with a real worker process running the real plan
job (planner, report, exports and plot). Budgets are small; the plans that must be seen running or
cancelled mid-run have a large budget on a tiny terrain (`long_plan_body`).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from mission.formats.waypoints import read_waypoints
from tests.gcs_planner.api.support import (
    long_plan_body,
    make_settings,
    plan_body,
    scenario,
    tiny_grid,
    wait_until,
    wall_of_threats,
)

TOKEN = "s3cret"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
EXPORTS = [
    "fence.waypoints",  # no rally.waypoints: the scenario has no rally points
    "mission.plan",
    "mission.waypoints",
    "path.geojson",
    "path.kml",
    "plot.png",
]


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = make_settings(
        tmp_path_factory.mktemp("api"),
        api_token=TOKEN,
        max_concurrent_jobs=50,
        max_particles=2000,
        max_iterations=2000,
        max_threats=10,
    )
    app = create_app(settings)
    with TestClient(app, raise_server_exceptions=False) as test_client:
        yield test_client


def get_plan(client: TestClient, plan_id: str) -> dict[str, Any]:
    response = client.get(f"/v1/plans/{plan_id}")
    assert response.status_code == 200
    body: dict[str, Any] = response.json()
    return body


def create(client: TestClient, body: dict[str, Any] | None = None) -> str:
    response = client.post("/v1/plans", json=body or plan_body(), headers=AUTH)
    assert response.status_code == 202, response.text
    body = response.json()
    assert body["status"] == "queued"
    return str(body["id"])


def test_health_and_readiness(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = wait_until(lambda: client.get("/readyz").json(), lambda b: b["status"] == "ready")
    assert ready == {"status": "ready", "database": True, "workers": True}


def test_a_plan_goes_from_queued_to_feasible_with_progress_and_report(client: TestClient) -> None:
    plan_id = create(client)
    done = wait_until(lambda: get_plan(client, plan_id), lambda b: b["status"] == "feasible")
    report = done["report"]
    assert done["progress"] == {"iteration": 10, "of": 10, "best_cost": report["cost"]["total"]}
    assert report["status"] == "feasible" and report["feasible"] is True
    assert (report["iterations"], report["particles"], report["nodes"]) == (10, 30, 6)
    assert report["history"][-1] == report["cost"]["total"] and len(report["history"]) == 10
    assert done["request"]["particles"] == 30
    assert sorted(done["exports"]) == EXPORTS
    plot = client.get(f"/v1/plans/{plan_id}/plot.png")
    assert plot.status_code == 200 and plot.content.startswith(b"\x89PNG")
    assert plot.headers["content-type"] == "image/png"
    assert plot.headers["content-disposition"] == f'attachment; filename="plan-{plan_id}.png"'
    waypoints = client.get(f"/v1/plans/{plan_id}/mission.waypoints")
    assert waypoints.headers["content-type"].startswith("text/plain")
    assert waypoints.text.startswith("QGC WPL 110")
    assert len(read_waypoints(waypoints.text)) >= 4


def test_an_infeasible_plan_has_a_plot_and_no_mission_files(client: TestClient) -> None:
    site = scenario()
    site["threats"] = wall_of_threats()
    plan_id = create(client, plan_body(scenario=site))
    done = wait_until(lambda: get_plan(client, plan_id), lambda b: b["status"] == "infeasible")
    assert done["exports"] == ["plot.png"] and done["report"]["feasible"] is False
    assert client.get(f"/v1/plans/{plan_id}/plot.png").content.startswith(b"\x89PNG")
    for name in ("mission.waypoints", "path.kml"):
        missing = client.get(f"/v1/plans/{plan_id}/{name}")
        assert missing.status_code == 404 and name in missing.json()["detail"]


def test_events_stream_progress_then_the_final_status(client: TestClient) -> None:
    # ~0.5 s of real planning (more on a loaded machine): several progress events, 50 ms apart
    body = plan_body(scenario=scenario(tiny_grid()), particles=500, iterations=1000, nodes=4)
    plan_id = create(client, body)
    events: list[tuple[str, dict[str, Any]]] = []
    with client.stream("GET", f"/v1/plans/{plan_id}/events") as response:
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/event-stream")
        name = ""
        for line in response.iter_lines():
            if line.startswith("event: "):
                name = line.removeprefix("event: ")
            elif line.startswith("data: "):
                events.append((name, json.loads(line.removeprefix("data: "))))
    names = [name for name, _ in events]
    assert names[-1] == "done" and names.count("done") == 1
    assert events[-1][1]["status"] == "feasible"
    steps = [data for name, data in events if name == "progress" and data["iteration"] >= 1]
    iterations = [data["iteration"] for data in steps]
    assert iterations == sorted(iterations) and len(iterations) >= 2
    assert all(data["status"] == "running" and data["of"] == 1000 for data in steps)
    costs = [data["best_cost"] for data in steps]
    assert costs == sorted(costs, reverse=True)  # the planner's best cost never rises
    final = get_plan(client, plan_id)
    assert events[-1][1]["iteration"] == 1000 and events[-1][1]["of"] == 1000
    assert events[-1][1]["best_cost"] == final["report"]["cost"]["total"] <= costs[0]


def test_events_of_a_finished_plan_end_at_once(client: TestClient) -> None:
    plan_id = create(client)
    wait_until(lambda: get_plan(client, plan_id), lambda b: b["status"] == "feasible")
    response = client.get(f"/v1/plans/{plan_id}/events")
    assert response.text.count("event: done") == 1 and "event: progress" not in response.text


def test_delete_cancels_a_running_plan(client: TestClient) -> None:
    plan_id = create(client, long_plan_body())
    running = wait_until(
        lambda: get_plan(client, plan_id),
        lambda b: b["status"] == "running" and b["progress"]["iteration"] >= 1,
    )
    assert running["progress"]["of"] == 2000 and running["progress"]["best_cost"] > 0
    assert running["report"] is None and running["exports"] == []
    response = client.delete(f"/v1/plans/{plan_id}", headers=AUTH)
    assert response.status_code == 202
    done = wait_until(lambda: get_plan(client, plan_id), lambda b: b["status"] != "running")
    assert done["status"] == "cancelled" and done["progress"]["iteration"] < 2000
    assert done["progress"]["iteration"] >= running["progress"]["iteration"]
    again = client.delete(f"/v1/plans/{plan_id}", headers=AUTH)
    assert again.status_code == 409 and "cancelled" in again.json()["detail"]
    assert client.get(f"/v1/plans/{plan_id}/mission.waypoints").status_code == 404


def test_exports_of_an_unfinished_plan_are_a_conflict(client: TestClient) -> None:
    plan_id = create(client, long_plan_body())
    response = client.get(f"/v1/plans/{plan_id}/mission.plan")
    assert response.status_code == 409
    client.delete(f"/v1/plans/{plan_id}", headers=AUTH)
    wait_until(lambda: get_plan(client, plan_id), lambda b: b["status"] == "cancelled")


def test_listing_pages_newest_first(client: TestClient) -> None:
    ids = [create(client) for _ in range(3)]
    page = client.get("/v1/plans", params={"limit": 2, "offset": 0}).json()
    assert [item["id"] for item in page["items"]] == ids[::-1][:2]
    assert page["limit"] == 2 and page["offset"] == 0 and page["total"] >= 3
    assert page["items"][0]["name"] == "api-test"
    rest = client.get("/v1/plans", params={"limit": 2, "offset": 1}).json()
    assert rest["items"][0]["id"] == ids[1]
    assert client.get("/v1/plans", params={"limit": 0}).status_code == 422


def test_unknown_ids_are_404(client: TestClient) -> None:
    for path in ("/v1/plans/nope", "/v1/plans/nope/events", "/v1/plans/nope/path.geojson"):
        response = client.get(path)
        assert response.status_code == 404 and "nope" in response.json()["detail"]
    assert client.delete("/v1/plans/nope", headers=AUTH).status_code == 404
    assert client.get("/v1/uploads/nope").status_code == 404
    assert client.get("/v1/terrains/nope").status_code == 404


def test_write_endpoints_need_the_token(client: TestClient) -> None:
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": TOKEN}):
        response = client.post("/v1/plans", json=plan_body(), headers=headers)
        assert response.status_code == 401
        assert response.headers["www-authenticate"] == "Bearer"
    response = client.post("/v1/terrains", files={"file": ("a.npy", b"x")})
    assert response.status_code == 401
    assert client.delete("/v1/plans/nope").status_code == 401
    assert client.post("/v1/plans/nope/uploads", json={"vehicle": "nobody"}).status_code == 401
    assert client.get("/v1/plans").status_code == 200  # reads stay open
