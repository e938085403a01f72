"""The live best path: the planner hands its leader's decoded nodes to `best_path`, the worker
forwards a thinned copy at most every PATH_INTERVAL_S on a progress message, and the plan's SSE
progress events carry it as `best_path` ([x_m, y_m] each, inside the terrain)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from multiprocessing import Pipe
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.jobs.events import plan_event
from gcs_planner.jobs.messages import JobProgress
from gcs_planner.jobs.worker import PathProgress, _Progress
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.terrain_io import load_terrain
from tests.gcs_planner.api.support import make_settings, plan_body, scenario, tiny_grid


def test_plan_event_carries_a_best_path_only_when_given() -> None:
    assert "best_path" not in plan_event("running", 1, 10, 2.0)
    event = plan_event("running", 1, 10, 2.0, best_path=[[1.0, 2.0]])
    assert event["best_path"] == [[1.0, 2.0]]


def test_the_worker_forwards_the_best_path_at_most_every_interval() -> None:
    ours, theirs = Pipe()
    progress = _Progress("p", ours)
    assert isinstance(progress, PathProgress)
    nodes = np.array([[10.04, 20.06, 300.0], [30.0, 40.0, 310.0]])
    progress.best_path(nodes)
    progress(1, 100, 5.0)
    first = theirs.recv()
    assert isinstance(first, JobProgress)
    assert first.best_path == [[10.0, 20.1], [30.0, 40.0]]
    progress.best_path(nodes + 1)  # within the interval: dropped
    progress.last_sent_s = 0.0  # let the next progress message go out at once
    progress(2, 100, 4.0)
    second = theirs.recv()
    assert second.iteration == 2 and second.best_path is None


def test_the_planner_reports_the_leaders_nodes_every_iteration() -> None:
    parsed = parse_scenario(scenario(tiny_grid()))
    problem = PlanningProblem.from_scenario(parsed, load_terrain(parsed.terrain, None))
    seen: list[np.ndarray[Any, Any]] = []
    iterations: list[int] = []
    options = PlanOptions(algorithm="pso", particles=20, iterations=7, nodes=3, seed=2)
    plan(problem, options, lambda k, _of, _c: iterations.append(k), lambda n: seen.append(n.copy()))
    assert len(seen) == len(iterations) >= 7
    assert all(nodes.shape == (3, 3) for nodes in seen[:7])


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = make_settings(tmp_path_factory.mktemp("paths"), max_particles=500)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def test_sse_progress_events_carry_the_current_best_path(client: TestClient) -> None:
    grid = tiny_grid()
    body = plan_body(scenario=scenario(grid), particles=500, iterations=1000, nodes=4)
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    paths: list[list[list[float]]] = []
    with client.stream("GET", f"/v1/plans/{plan_id}/events") as stream:
        for line in stream.iter_lines():
            if line.startswith("data: "):
                data = json.loads(line.removeprefix("data: "))
                if data.get("best_path"):
                    paths.append(data["best_path"])
    assert paths, "no progress event carried a best path"
    size_m = (len(grid["grid_m"]) - 1) * grid["cell_size_m"]
    for path in paths:
        assert len(path) == 4
        assert all(-1 <= x <= size_m + 1 and -1 <= y <= size_m + 1 for x, y in path)


def test_hillshade_routes_draw_the_builtin_and_refuse_unknown_terrains(
    client: TestClient,
) -> None:
    png = client.get("/v1/terrains/builtin/jacksboro/hillshade.png")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG\r\n\x1a\n")
    assert "immutable" in png.headers["cache-control"]
    meta = client.get("/v1/terrains/builtin/jacksboro/hillshade.json").json()
    assert meta["bounds_m"]["x_min"] == pytest.approx(-meta["cell_x_m"] / 2)
    assert meta["bounds_m"]["x_max"] == pytest.approx((meta["cols"] - 0.5) * meta["cell_x_m"])
    heights = meta["heights"]["rows_north_to_south"]
    assert meta["min_m"] <= min(map(min, heights)) <= max(map(max, heights)) <= meta["max_m"]
    missing = client.get("/v1/terrains/builtin/nowhere/hillshade.png")
    assert missing.status_code == 404 and "nowhere" in missing.json()["detail"]
    assert client.get("/v1/terrains/0123abcd/hillshade.json").status_code == 404


def test_a_stored_terrain_is_drawn_in_the_helper(client: TestClient) -> None:
    import io

    buffer = io.BytesIO()
    rows = np.add.outer(np.arange(40.0), np.arange(50.0)) * 3.0
    np.save(buffer, rows)
    created = client.post(
        "/v1/terrains",
        files={"file": ("ramp.npy", buffer.getvalue(), "application/octet-stream")},
        data={"cell_size_m": "25"},
    )
    assert created.status_code == 201, created.text
    terrain_id = created.json()["id"]
    png = client.get(f"/v1/terrains/{terrain_id}/hillshade.png")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG")
    meta = client.get(f"/v1/terrains/{terrain_id}/hillshade.json").json()
    assert (meta["rows"], meta["cols"], meta["cell_x_m"]) == (40, 50, 25.0)
    assert meta["heights"]["rows_north_to_south"][0][:2] == [0.0, 3.0]


def test_the_page_and_the_map_library_are_served_and_nothing_else(client: TestClient) -> None:
    index = client.get("/")
    assert index.status_code == 200 and "/web/main.js" in index.text
    assert client.get("/web/main.js").headers["content-type"].startswith("text/javascript")
    assert client.get("/web/vendor/leaflet/leaflet.js").status_code == 200
    assert client.get("/web/vendor/leaflet/leaflet.css").status_code == 200
    for path in ("/web/__init__.py", "/web/vendor/leaflet/leaflet-src.js.map", "/web/nope.js"):
        assert client.get(path).status_code == 404, path
    assert client.get("/web/config.json").json()["token_required"] is False
