"""The plan's fence and rally over HTTP: the `fence.waypoints` / `rally.waypoints` exports, and
`POST /v1/plans/{id}/uploads` with `parts`, each part uploaded to a real mock vehicle with its
mission_type, verified by read-back and reported per part in `GET /v1/uploads/{id}`."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.core.config import VehicleConfig
from mission.formats.fence_files import read_fence_waypoints, read_rally_waypoints
from mission.items import MissionType
from mission.mock import MockAutopilot
from tests.gcs_planner.api.support import make_settings, plan_body, scenario, wait_until

RALLY = [{"x_m": 100.0, "y_m": 150.0, "agl_m": 40.0}]


@pytest.fixture(scope="module")
def vehicle() -> Iterator[MockAutopilot]:
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        yield autopilot


@pytest.fixture(scope="module")
def client(
    tmp_path_factory: pytest.TempPathFactory, vehicle: MockAutopilot
) -> Iterator[TestClient]:
    vehicles = [VehicleConfig(name="mock", url=vehicle.connect_url)]
    settings = make_settings(
        tmp_path_factory.mktemp("fence"), vehicles=vehicles, upload_timeout_s=3.0
    )
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def finished_plan(client: TestClient, rally: bool) -> str:
    data = scenario(threats=1)
    if rally:
        data["rally"] = RALLY
    response = client.post("/v1/plans", json=plan_body(scenario=data))
    assert response.status_code == 202, response.text
    plan_id = str(response.json()["id"])
    done = wait_until(
        lambda: client.get(f"/v1/plans/{plan_id}").json(),
        lambda b: b["status"] not in {"queued", "running"},
    )
    assert done["status"] == "feasible", done
    return plan_id


def upload(client: TestClient, plan_id: str, **body: Any) -> dict[str, Any]:
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "mock", **body})
    assert response.status_code == 202, response.text
    result: dict[str, Any] = wait_until(
        lambda: client.get(f"/v1/uploads/{response.json()['id']}").json(),
        lambda b: b["status"] not in {"queued", "running"},
    )
    return result


def test_every_part_is_uploaded_with_its_mission_type_and_verified(
    client: TestClient, vehicle: MockAutopilot
) -> None:
    plan_id = finished_plan(client, rally=True)
    fence = client.get(f"/v1/plans/{plan_id}/fence.waypoints")
    rally = client.get(f"/v1/plans/{plan_id}/rally.waypoints")
    assert fence.status_code == rally.status_code == 200
    assert "plan-" in fence.headers["content-disposition"]
    fence_items, rally_items = read_fence_waypoints(fence.text), read_rally_waypoints(rally.text)
    report = client.get(f"/v1/plans/{plan_id}").json()["report"]
    assert report["fence"]["path_inside"] is True and len(report["rally"]) == 1

    done = upload(client, plan_id)
    assert done["status"] == "verified", done
    assert [(p["part"], p["mission_type"], p["status"]) for p in done["parts"]] == [
        ("mission", 0, "verified"),
        ("fence", 1, "verified"),
        ("rally", 2, "verified"),
    ]
    assert done["parts"][1]["items_sent"] == len(fence_items)
    assert done["parts"][1]["readback"]["matches"] is True
    assert [i.command for i in vehicle.mission(MissionType.FENCE)] == [
        i.command for i in fence_items
    ]
    assert len(vehicle.mission(MissionType.RALLY)) == len(rally_items) == 1


def test_parts_chooses_what_is_uploaded(client: TestClient, vehicle: MockAutopilot) -> None:
    plan_id = finished_plan(client, rally=False)
    assert client.get(f"/v1/plans/{plan_id}/rally.waypoints").status_code == 404
    done = upload(client, plan_id)  # default: the parts the plan has
    assert [p["part"] for p in done["parts"]] == ["mission", "fence"]
    done = upload(client, plan_id, parts=["fence"])
    assert done["status"] == "verified"
    assert [(p["part"], p["status"]) for p in done["parts"]] == [("fence", "verified")]


@pytest.mark.parametrize(
    ("parts", "field", "message"),
    [
        (["rally"], "parts[0]", "has no rally to upload"),
        (["fence", "fence"], "parts", "twice"),
        (["survey"], "parts[0]", "mission"),
        ([], "parts", "at least 1"),
    ],
)
def test_bad_parts_are_422_naming_the_field(
    client: TestClient, parts: list[str], field: str, message: str
) -> None:
    plan_id = finished_plan(client, rally=False)
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "mock", "parts": parts})
    assert response.status_code == 422, response.text
    errors = {e["field"]: e["msg"] for e in response.json()["detail"]}
    assert field in errors and message in errors[field], errors


def test_a_refused_part_fails_the_upload_and_the_rest_is_not_sent() -> None:
    from gcs_planner.jobs.upload_parts import upload_parts
    from mission.formats.waypoints import write_waypoints
    from mission.geofence import FenceCircle, GeoFence, RallyPoint, fence_items, rally_items
    from mission.items import MissionItem

    mission = [
        MissionItem.home(-35.36, 149.16, 500.0),
        MissionItem.waypoint(-35.36, 149.161, 30, 3),
    ]
    circles = tuple(FenceCircle(-35.36, 149.16, 10.0 + i) for i in range(4))
    texts = {
        "mission": write_waypoints(mission),
        "fence": write_waypoints(fence_items(GeoFence(circles=circles))),
        "rally": write_waypoints(rally_items([RallyPoint(-35.36, 149.16, 40.0)])),
    }
    with MockAutopilot("udpin:127.0.0.1:0", capacity=3) as autopilot:
        vehicle = VehicleConfig(name="small", url=autopilot.connect_url)
        outcome = upload_parts(vehicle, texts, timeout_s=2.0)
        assert len(autopilot.mission()) == 2 and autopilot.mission(MissionType.FENCE) == []
    assert not outcome.verified and outcome.ack_name == "NO_SPACE"
    assert outcome.error is not None and outcome.error.startswith("fence: ")
    assert outcome.readback is not None
    parts = {p["part"]: p for p in outcome.readback["parts"]}
    assert parts["mission"]["status"] == "verified" and parts["mission"]["readback"]["matches"]
    assert parts["fence"]["status"] == "failed" and parts["fence"]["ack_name"] == "NO_SPACE"
    assert parts["rally"]["status"] == "not_sent" and parts["rally"]["items"] == 1
