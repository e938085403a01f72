"""The whole service over real sockets: uvicorn on a free port, a mock autopilot on another.

Upload a real DEM, plan with a tiny budget, follow progress over SSE, download every export,
upload the mission to the configured vehicle and find the vehicle's stored mission equal to the
exported `.waypoints`.
"""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from gcs_planner.api.main import create_app
from gcs_planner.core.config import VehicleConfig
from mission.formats.waypoints import read_waypoints
from mission.link.compare import mission_differences
from mission.link.messages import MissionResult
from mission.mock import MockAutopilot
from tests.e2e.support import ServerThread, poll, sse_events, wait_ready
from tests.gcs_planner.api.support import make_settings, plan_body, scenario

pytestmark = pytest.mark.e2e
SHARED_DEM = Path(__file__).resolve().parents[3] / "shared/testdata/terrain/ChrismasTerrain.tif"

EXPORT_TYPES = {
    "mission.waypoints": ("text/plain", ".waypoints"),
    "mission.plan": ("application/json", ".plan"),
    "path.geojson": ("application/geo+json", ".geojson"),
    "path.kml": ("application/vnd.google-earth.kml+xml", ".kml"),
    "plot.png": ("image/png", ".png"),
}


def jacksboro_npy() -> bytes:
    """matplotlib's bundled USGS DEM (real data) as a .npy file."""
    from matplotlib import cbook

    dem: Any = cbook.get_sample_data("jacksboro_fault_dem.npz")
    buffer = io.BytesIO()
    np.save(buffer, np.asarray(dem["elevation"], dtype=np.float32))
    return buffer.getvalue()


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    state = tmp_path_factory.mktemp("vehicle") / "mission.waypoints"
    autopilot = MockAutopilot(listen="udpin:127.0.0.1:0", profile="ardupilot", state_path=state)
    autopilot.start()
    try:
        yield autopilot
    finally:
        autopilot.stop()


@pytest.fixture(scope="module")
def full_vehicle() -> Iterator[Any]:
    """A vehicle that refuses every upload with MISSION_ACK NO_SPACE."""
    autopilot = MockAutopilot(listen="udpin:127.0.0.1:0", reject=MissionResult.NO_SPACE)
    autopilot.start()
    try:
        yield autopilot
    finally:
        autopilot.stop()


@pytest.fixture(scope="module")
def client(
    vehicle: Any, full_vehicle: Any, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[httpx.Client]:
    settings = make_settings(
        tmp_path_factory.mktemp("service"),
        upload_timeout_s=5.0,
        max_upload_bytes=8_000_000,
        max_grid_cells=1_000_000,
        vehicles=[
            VehicleConfig(name="mock", url=vehicle.connect_url, profile="ardupilot"),
            VehicleConfig(name="full", url=full_vehicle.connect_url),
        ],
    )
    with (
        ServerThread(create_app(settings)) as server,
        httpx.Client(base_url=server.base_url, timeout=30.0) as http,
    ):
        wait_ready(http)
        yield http


def test_dem_to_plan_to_exports_to_vehicle(client: httpx.Client, vehicle: Any) -> None:
    response = client.post(
        "/v1/terrains", files={"file": ("jacksboro.npy", jacksboro_npy())}, data={"cell_size_m": 80}
    )
    assert response.status_code == 201, response.text
    terrain = response.json()
    assert (terrain["rows"], terrain["cols"]) == (344, 403)
    assert 230 < terrain["min_m"] < terrain["max_m"] < 1100

    body = plan_body(scenario=scenario({"id": terrain["id"]}, threats=1))
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    assert response.json()["status"] == "queued"
    plan_id = response.json()["id"]

    events = list(sse_events(client, f"/v1/plans/{plan_id}/events"))
    assert events[-1][0] == "done"
    assert events[-1][1]["status"] == "feasible", events[-1]
    progress = [data for name, data in events if name == "progress" and data["of"] == 10]
    assert progress and all(1 <= data["iteration"] <= 10 for data in progress)

    plan = client.get(f"/v1/plans/{plan_id}").json()
    assert plan["status"] == "feasible" and plan["report"]
    assert plan["progress"]["iteration"] == 10 and plan["progress"]["of"] == 10
    assert set(EXPORT_TYPES) <= set(plan["exports"])

    files: dict[str, httpx.Response] = {}
    for name, (media_type, suffix) in EXPORT_TYPES.items():
        download = client.get(f"/v1/plans/{plan_id}/{name}")
        assert download.status_code == 200, name
        assert download.headers["content-type"].split(";")[0] == media_type
        disposition = download.headers["content-disposition"]
        assert disposition == f'attachment; filename="plan-{plan_id}{suffix}"'
        files[name] = download
    exported = read_waypoints(files["mission.waypoints"].text)
    assert len(exported) >= 4
    assert json.loads(files["mission.plan"].text)["fileType"] == "Plan"
    assert json.loads(files["path.geojson"].text)["type"] in {"FeatureCollection", "Feature"}
    assert ET.fromstring(files["path.kml"].content).tag.endswith("kml")
    assert files["plot.png"].content.startswith(b"\x89PNG\r\n\x1a\n")

    vehicles = client.get("/v1/vehicles").json()
    assert [v["name"] for v in vehicles] == ["mock", "full"]
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "mock"})
    assert response.status_code == 202 and response.json()["status"] == "queued"
    upload = poll(client, f"/v1/uploads/{response.json()['id']}", {"verified", "failed"})
    assert upload["status"] == "verified", upload
    assert upload["readback"]["matches"] is True
    assert upload["readback"]["items_sent"] == len(exported)
    assert upload["readback"]["differences"] == []

    # Equal item for item, every field, as the MAVLink wire carries them (params and z float32).
    stored = vehicle.mission()
    assert len(stored) == len(exported)
    assert mission_differences(exported, stored) == []
    state_path: Path = vehicle.state_path
    from_state_file = read_waypoints(state_path.read_text(encoding="utf-8"))
    assert mission_differences(exported, from_state_file) == []
    assert [(i.seq, i.command, i.x, i.y) for i in from_state_file] == [
        (i.seq, i.command, i.x, i.y) for i in exported
    ]


@pytest.mark.skipif(not SHARED_DEM.exists(), reason="../shared/testdata is not available")
def test_a_real_geotiff_is_uploaded_and_planned_over(client: httpx.Client) -> None:
    with SHARED_DEM.open("rb") as dem:
        response = client.post("/v1/terrains", files={"file": ("christmas.tif", dem)})
    assert response.status_code == 201, response.text
    terrain = response.json()
    assert (terrain["rows"], terrain["cols"]) == (879, 1045)
    assert (terrain["cell_x_m"], terrain["cell_y_m"]) == (5.0, 5.0)
    assert 0.0 <= terrain["min_m"] < 60.0 and 290.0 < terrain["max_m"] < 300.0
    site = scenario({"id": terrain["id"]})
    site["start"] = {"x_m": 500.0, "y_m": 500.0, "agl_m": 40.0}
    site["goal"] = {"x_m": 4000.0, "y_m": 3500.0, "agl_m": 40.0}
    response = client.post("/v1/plans", json=plan_body(scenario=site))
    assert response.status_code == 202, response.text
    plan = poll(client, f"/v1/plans/{response.json()['id']}", {"feasible", "infeasible", "failed"})
    assert plan["status"] in {"feasible", "infeasible"}, plan
    assert plan["report"] and plan["progress"]["iteration"] == 10


def test_a_vehicle_that_refuses_reports_the_ack_code(client: httpx.Client) -> None:
    response = client.post("/v1/plans", json=plan_body(scenario=scenario(threats=1)))
    plan_id = response.json()["id"]
    plan = poll(client, f"/v1/plans/{plan_id}", {"feasible", "infeasible", "failed"})
    assert plan["status"] == "feasible"
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "full"})
    assert response.status_code == 202
    upload = poll(client, f"/v1/uploads/{response.json()['id']}", {"verified", "failed"})
    assert upload["status"] == "failed"
    assert (upload["ack_code"], upload["ack_name"]) == (4, "NO_SPACE")
    assert upload["timed_out"] is False and "NO_SPACE" in upload["error"]
