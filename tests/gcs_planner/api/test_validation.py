"""Bad input over HTTP: 422 with field path and reason, limits named, never a 500.

The plans that are accepted run the real plan job in a worker process, with small budgets."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from tests.gcs_planner.api.support import (
    long_plan_body,
    make_settings,
    plan_body,
    scenario,
    wait_until,
)


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = make_settings(tmp_path_factory.mktemp("validation"), max_concurrent_jobs=2)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def errors_of(response: Any) -> dict[str, str]:
    assert response.status_code == 422, response.text
    return {error["field"]: error["msg"] for error in response.json()["detail"]}


def run_to_end(client: TestClient, body: dict[str, Any]) -> dict[str, Any]:
    """Submit a plan and wait for its final status (so no test leaves work for the next)."""
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    final = {"feasible", "infeasible", "failed", "cancelled"}
    done: dict[str, Any] = wait_until(
        lambda: client.get(f"/v1/plans/{plan_id}").json(), lambda b: b["status"] in final
    )
    return done


def npy_bytes(grid: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, grid)
    return buffer.getvalue()


def test_a_server_file_path_is_refused(client: TestClient) -> None:
    body = plan_body(scenario=scenario({"file": "/etc/passwd"}))
    errors = errors_of(client.post("/v1/plans", json=body))
    assert list(errors) == ["scenario.terrain"]
    assert "not accepted over HTTP" in errors["scenario.terrain"]


def test_a_bad_field_is_named_with_its_path(client: TestClient) -> None:
    body = plan_body()
    body["scenario"]["uav"]["max_agl_m"] = -5
    body["scenario"]["threats"] = [{"x_m": 1, "y_m": 2, "radius_m": 0}]
    errors = errors_of(client.post("/v1/plans", json=body))
    assert "scenario.uav.max_agl_m" in errors
    assert "greater than 0" in errors["scenario.threats[0].radius_m"]


def test_a_bad_grid_terrain_is_named(client: TestClient) -> None:
    body = plan_body(scenario=scenario({"grid_m": [[1, 2], [3]], "cell_size_m": 10}))
    errors = errors_of(client.post("/v1/plans", json=body))
    assert errors == {"scenario.terrain.grid_m": "must be a rectangle of at least 2 x 2 elevations"}
    body = plan_body(scenario=scenario({"foo": 1}))
    errors = errors_of(client.post("/v1/plans", json=body))
    assert list(errors) == ["scenario.terrain"]
    assert errors["scenario.terrain"].startswith("matches none of the accepted forms: GridTerrain")


def test_mission_options_the_autopilot_refuses_are_named(client: TestClient) -> None:
    mission = {"autopilot": "px4", "alt_frame": "terrain", "speed_m_s": 12, "end": "rtl"}
    errors = errors_of(client.post("/v1/plans", json=plan_body(mission=mission)))
    assert list(errors) == ["mission.alt_frame"]


def test_limits_are_named(client: TestClient) -> None:
    big = {"synthetic": {"rows": 1000, "cols": 1000}}
    body = plan_body(particles=101, iterations=5001, nodes=31, scenario=scenario(big, threats=4))
    errors = errors_of(client.post("/v1/plans", json=body))
    assert "max_particles=100" in errors["particles"]
    assert "max_iterations=5000" in errors["iterations"]
    assert "max_nodes=30" in errors["nodes"]
    assert "max_threats=3" in errors["scenario.threats"]
    assert "max_grid_cells=250000" in errors["scenario.terrain"]


def test_json_nan_and_infinity_are_refused_where_they_are(client: TestClient) -> None:
    text = json.dumps(plan_body()).replace('"x_m": 50.0', '"x_m": NaN', 1)
    text = text.replace('"radius_m": 60.0', '"radius_m": Infinity')
    body = json.loads(text)
    body["scenario"]["threats"] = [json.loads('{"x_m": 1, "y_m": 2, "radius_m": Infinity}')]
    response = client.post(
        "/v1/plans", content=json.dumps(body), headers={"content-type": "application/json"}
    )
    errors = errors_of(response)
    assert errors == {
        "scenario.start.x_m": "must be a finite number",
        "scenario.threats[0].radius_m": "must be a finite number",
    }


def test_unknown_terrain_id_and_not_json(client: TestClient) -> None:
    errors = errors_of(client.post("/v1/plans", json=plan_body(scenario=scenario({"id": "nope"}))))
    assert "no uploaded terrain 'nope'" in errors["scenario.terrain.id"]
    response = client.post(
        "/v1/plans", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert response.status_code == 422


def test_too_many_active_plans_is_429_naming_the_limit(client: TestClient) -> None:
    # the largest budget the limits allow, on a tiny terrain: seconds of real planning each
    long_body = long_plan_body(particles=100, iterations=5000, nodes=30)
    ids = [client.post("/v1/plans", json=long_body).json()["id"]]
    ids.append(client.post("/v1/plans", json=long_body).json()["id"])
    response = client.post("/v1/plans", json=plan_body())
    assert response.status_code == 429 and "max_concurrent_jobs=2" in response.json()["detail"]
    for plan_id in ids:
        assert client.delete(f"/v1/plans/{plan_id}").status_code == 202
    for plan_id in ids:
        wait_until(
            lambda p=plan_id: client.get(f"/v1/plans/{p}").json(),
            lambda b: b["status"] == "cancelled",
        )
    assert run_to_end(client, plan_body())["status"] == "feasible"


def test_terrain_upload_and_read_back(client: TestClient) -> None:
    # 40 x 44 cells of 30 m (1170 m x 1290 m) of a 0-11 m sawtooth: room for the default plan
    grid = np.arange(40 * 44, dtype=np.float32).reshape(40, 44) % 12 + 100
    response = client.post(
        "/v1/terrains", files={"file": ("dem.npy", npy_bytes(grid))}, data={"cell_size_m": "30"}
    )
    assert response.status_code == 201, response.text
    created = response.json()
    assert (created["rows"], created["cols"], created["cells"]) == (40, 44, 1760)
    assert (created["min_m"], created["max_m"]) == (100.0, 111.0)
    assert created["cell_x_m"] == 30.0 and created["filename"] == "dem.npy"
    assert client.get(f"/v1/terrains/{created['id']}").json() == created
    body = plan_body(scenario=scenario({"id": created["id"]}))
    done = run_to_end(client, body)
    assert done["status"] == "feasible", done["error"]
    assert "mission.waypoints" in done["exports"]


def test_an_esri_ascii_grid_carries_its_cell_size(client: TestClient) -> None:
    text = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 12.5\n1 2 3\n4 5 6\n"
    response = client.post("/v1/terrains", files={"file": ("dem.asc", text.encode())})
    assert response.status_code == 201, response.text
    created = response.json()
    assert (created["rows"], created["cols"], created["cell_x_m"]) == (2, 3, 12.5)
    assert (created["min_m"], created["max_m"]) == (1.0, 6.0)


def test_terrain_upload_errors(client: TestClient) -> None:
    grid = np.zeros((3, 4))
    errors = errors_of(client.post("/v1/terrains", files={"file": ("dem.npy", npy_bytes(grid))}))
    assert "cell_size_m" in errors or "file" in errors
    errors = errors_of(
        client.post(
            "/v1/terrains", files={"file": ("x.npy", b"garbage")}, data={"cell_size_m": "5"}
        )
    )
    assert "file" in errors
    errors = errors_of(
        client.post(
            "/v1/terrains", files={"file": ("x.doc", b"garbage")}, data={"cell_size_m": "5"}
        )
    )
    assert "file" in errors
    assert "cell_size_m" in errors_of(
        client.post("/v1/terrains", files={"file": ("a.npy", b"x")}, data={"cell_size_m": "-1"})
    )
    assert "file" in errors_of(client.post("/v1/terrains", data={"cell_size_m": "5"}))


def test_a_terrain_with_no_data_cells_is_refused(client: TestClient) -> None:
    grid = np.ones((4, 4))
    grid[1, 2] = np.nan
    response = client.post(
        "/v1/terrains", files={"file": ("x.npy", npy_bytes(grid))}, data={"cell_size_m": "5"}
    )
    assert errors_of(response) == {"file": "1 of 16 cells are no-data or not finite"}


def test_terrain_size_limits_are_413_naming_the_limit(client: TestClient) -> None:
    too_big = b"\0" * 2_000_001
    response = client.post(
        "/v1/terrains", files={"file": ("x.npy", too_big)}, data={"cell_size_m": "5"}
    )
    assert response.status_code == 413 and "max_upload_bytes=2000000" in response.json()["detail"]
    grid = np.zeros((600, 500), dtype=np.uint8)
    response = client.post(
        "/v1/terrains", files={"file": ("x.npy", npy_bytes(grid))}, data={"cell_size_m": "5"}
    )
    assert response.status_code == 413 and "max_grid_cells=250000" in response.json()["detail"]


def test_uploads_to_an_unknown_vehicle_or_unfinished_plan(client: TestClient) -> None:
    done = run_to_end(client, plan_body())
    assert done["status"] == "feasible", done["error"]
    plan_id = done["id"]
    errors = errors_of(client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "ghost"}))
    assert "ghost" in errors["vehicle"] and "nobody" in errors["vehicle"]
    assert errors_of(client.post(f"/v1/plans/{plan_id}/uploads", json={})) == {
        "vehicle": "Field required"
    }
    assert client.post("/v1/plans/nope/uploads", json={"vehicle": "nobody"}).status_code == 404
    vehicles = client.get("/v1/vehicles").json()
    assert vehicles == [
        {"name": "nobody", "profile": "ardupilot", "target_system": 1, "target_component": 1}
    ]


def test_an_upload_to_a_silent_vehicle_fails_with_a_timeout(client: TestClient) -> None:
    done = run_to_end(client, plan_body())
    assert done["status"] == "feasible" and "mission.waypoints" in done["exports"]
    plan_id = done["id"]
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "nobody"})
    assert response.status_code == 202 and response.json()["status"] == "queued"
    upload_id = response.json()["id"]
    done = wait_until(
        lambda: client.get(f"/v1/uploads/{upload_id}").json(), lambda b: b["status"] == "failed"
    )
    assert done["timed_out"] is True and done["ack_code"] is None
    assert done["plan_id"] == plan_id and done["vehicle"] == "nobody"
    assert "heartbeat" in done["error"].lower() or "timeout" in done["error"].lower()
