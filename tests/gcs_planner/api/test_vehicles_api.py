"""The vehicle routes in-process: configuration and state without the connection string, the
track's query, and every answer of the commands route (200, 401, 404, 409, 422, 503, 504)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, get_args

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.api.models import VehicleCommand
from gcs_planner.core.config import VehicleConfig
from mission.link.actions import ACTIONS
from mission.mock import MockAutopilot
from tests.gcs_planner.api.support import (
    free_tcp_port,
    free_udp_port,
    make_settings,
    plan_body,
)
from tests.gcs_planner.vehicles.support import DeafVehicle, SerialBridge, wait_for

TOKEN = "s3cret-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
CLOSED_PORT = free_tcp_port()  # nothing listens there: the link cannot be opened
SILENT_PORT = free_udp_port()  # nothing answers there: the link opens, the vehicle is silent


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SerialBridge]:
    """A mock autopilot behind a serial port (a pseudo-terminal)."""
    with MockAutopilot("udpin:127.0.0.1:0") as behind:
        folder = tmp_path_factory.mktemp("dev")
        bridge = SerialBridge(folder / "ttyACM0", behind.address).plug()
        yield bridge
        bridge.unplug()


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory, serial: SerialBridge) -> Iterator[TestClient]:
    with MockAutopilot("udpin:127.0.0.1:0") as mock, DeafVehicle() as deaf:
        vehicles = [
            VehicleConfig(name="mock", url=mock.connect_url),
            VehicleConfig(name="serial", url=f"{serial.path},57600"),
            VehicleConfig(name="deaf", url=deaf.connect_url),
            VehicleConfig(name="closed", url=f"tcp:127.0.0.1:{CLOSED_PORT}"),
            VehicleConfig(name="silent", url=f"udpout:127.0.0.1:{SILENT_PORT}", profile="px4"),
        ]
        settings = make_settings(
            tmp_path_factory.mktemp("vehicles"),
            vehicles=vehicles,
            api_token=TOKEN,
            command_timeout_s=0.2,
            command_retries=1,
        )
        with TestClient(create_app(settings)) as test_client:
            for name in ("mock", "deaf", "serial"):
                wait_for(lambda n=name: state(test_client, n), lambda s: s["connected"])  # type: ignore[misc]
            yield test_client


def state(client: TestClient, name: str) -> dict[str, Any]:
    body: dict[str, Any] = client.get(f"/v1/vehicles/{name}").json()["state"]
    return body


def command(client: TestClient, name: str, body: dict[str, Any]) -> Any:
    return client.post(f"/v1/vehicles/{name}/commands", json=body, headers=AUTH)


def test_the_command_names_are_the_link_s_actions() -> None:
    assert get_args(VehicleCommand) == ACTIONS


def test_a_vehicle_is_its_configuration_link_and_state_never_its_url(client: TestClient) -> None:
    body = client.get("/v1/vehicles/mock").json()
    assert {k: body[k] for k in ("name", "profile", "target_system", "target_component")} == {
        "name": "mock",
        "profile": "ardupilot",
        "target_system": 1,
        "target_component": 1,
    }
    assert body["link"] == {"open": True, "opens": 1, "error": None}
    vehicle_state = body["state"]
    assert vehicle_state["connected"] is True and 0 <= vehicle_state["last_heartbeat_s"] <= 3
    assert (vehicle_state["autopilot"], vehicle_state["vehicle_type"]) == (
        "ardupilotmega",
        "quadrotor",
    )
    assert vehicle_state["armed"] is False and vehicle_state["mode"] == "STABILIZE"
    assert set(vehicle_state) >= {"position", "velocity_m_s", "heading_deg", "mission"}
    assert set(vehicle_state["mission"]) == {"current_seq", "total", "state"}
    assert set(vehicle_state["battery"]) == {"voltage_v", "remaining_pct"}
    assert vehicle_state["fence"] == {"breached": False, "breach_count": 0}

    closed = wait_for(
        lambda: client.get("/v1/vehicles/closed").json(),
        lambda b: b["link"]["error"] is not None,
    )
    assert closed["link"]["open"] is False and closed["state"]["connected"] is False
    assert "cannot open '<vehicle connection>'" in closed["link"]["error"]
    everything = str(closed) + client.get("/v1/vehicles").text
    assert str(CLOSED_PORT) not in everything and "tcp:" not in everything
    assert client.get("/v1/vehicles/ghost").status_code == 404


def test_the_track_holds_the_positions_received(client: TestClient) -> None:
    track = wait_for(
        lambda: client.get("/v1/vehicles/mock/track").json(), lambda t: len(t["points"]) >= 3
    )
    assert track["vehicle"] == "mock" and track["capacity"] == 6000
    points = track["points"]
    assert [p["t_s"] for p in points] == sorted(p["t_s"] for p in points)
    assert all(p["t_s"] <= track["now_s"] for p in points)
    newer = client.get("/v1/vehicles/mock/track", params={"since_s": track["now_s"]}).json()
    assert all(p["t_s"] > track["now_s"] for p in newer["points"])
    for bad in ("-1", "nan", "inf", "soon"):
        response = client.get("/v1/vehicles/mock/track", params={"since_s": bad})
        assert response.status_code == 422, bad
        assert response.json()["detail"][0]["field"] == "since_s"
    assert client.get("/v1/vehicles/ghost/track").status_code == 404
    assert client.get("/v1/vehicles/ghost/events").status_code == 404


def test_a_command_is_run_and_answered_with_the_ack_result(client: TestClient) -> None:
    response = command(client, "mock", {"command": "arm"})
    assert response.status_code == 200, response.text
    assert response.json() == {
        "vehicle": "mock",
        "command": "arm",
        "mav_command": "COMPONENT_ARM_DISARM",
        "result": "ACCEPTED",
        "attempts": 1,
        "via": "COMMAND_LONG",
    }
    wait_for(lambda: state(client, "mock"), lambda s: s["armed"] is True)
    assert command(client, "mock", {"command": "disarm"}).json()["result"] == "ACCEPTED"
    wait_for(lambda: state(client, "mock"), lambda s: s["armed"] is False)


def test_a_refusal_is_409_naming_the_mav_result(client: TestClient) -> None:
    response = command(client, "mock", {"command": "start"})  # no mission to start
    assert response.status_code == 409, response.text
    assert response.json() == {
        "detail": "MISSION_START refused: COMMAND_ACK FAILED",
        "result": "FAILED",
    }


def test_a_vehicle_that_does_not_answer_is_504_naming_the_command(client: TestClient) -> None:
    response = command(client, "deaf", {"command": "rtl"})
    assert response.status_code == 504, response.text
    assert response.json()["detail"].startswith("NAV_RETURN_TO_LAUNCH timed out: no COMMAND_ACK")


def test_a_vehicle_that_cannot_be_reached_is_named(client: TestClient) -> None:
    silent = command(client, "silent", {"command": "arm"})
    assert silent.status_code == 504, silent.text
    assert silent.json()["detail"].startswith("no heartbeat from vehicle 'silent' (system 1)")
    wait_for(
        lambda: client.get("/v1/vehicles/closed").json(),
        lambda b: b["link"]["error"] is not None,
    )
    closed = command(client, "closed", {"command": "arm"})
    assert closed.status_code == 503, closed.text
    detail = closed.json()["detail"]
    assert "the link to vehicle 'closed' is not open" in detail
    assert str(CLOSED_PORT) not in detail and closed.headers["Retry-After"] == "5"


@pytest.mark.parametrize(
    ("body", "field", "reason"),
    [
        ({"command": "fly"}, "command", "Input should be 'arm', 'disarm'"),
        ({}, "command", "Field required"),
        ({"command": "set_current"}, "seq", "set_current needs seq"),
        ({"command": "set_current", "seq": -1}, "seq", "greater than or equal to 0"),
        ({"command": "set_current", "seq": 70000}, "seq", "less than or equal to 65535"),
        ({"command": "arm", "seq": 3}, "seq", "seq is only taken by set_current"),
        ({"command": "arm", "force": True}, "force", "Extra inputs are not permitted"),
    ],
)
def test_bad_commands_are_422_naming_the_field(
    client: TestClient, body: dict[str, Any], field: str, reason: str
) -> None:
    response = command(client, "mock", body)
    assert response.status_code == 422, response.text
    errors = {error["field"]: error["msg"] for error in response.json()["detail"]}
    assert reason in errors[field]


def test_commands_need_the_token_and_a_configured_vehicle(client: TestClient) -> None:
    unauthorized = client.post("/v1/vehicles/mock/commands", json={"command": "arm"})
    assert unauthorized.status_code == 401
    assert command(client, "ghost", {"command": "arm"}).status_code == 404
    assert state(client, "mock")["armed"] is False  # nothing was sent


def test_an_upload_goes_over_the_live_link_the_serial_port_opened_once(
    client: TestClient, serial: SerialBridge
) -> None:
    response = client.post("/v1/plans", json=plan_body(), headers=AUTH)
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    plan = wait_for(
        lambda: client.get(f"/v1/plans/{plan_id}").json(),
        lambda b: b["status"] not in {"queued", "running"},
        timeout_s=60.0,
    )
    assert plan["status"] == "feasible", plan
    held: list[int] = []
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "serial"}, headers=AUTH)
    assert response.status_code == 202, response.text

    def sampled_upload() -> dict[str, Any]:
        held.append(serial.open_count())
        upload: dict[str, Any] = client.get(f"/v1/uploads/{response.json()['id']}").json()
        return upload

    upload = wait_for(sampled_upload, lambda b: b["status"] in {"verified", "failed"})
    assert upload["status"] == "verified", upload
    assert set(held) == {1}  # the link's descriptor only: the upload opened nothing
    assert client.get("/v1/vehicles/serial").json()["link"]["opens"] == 1
