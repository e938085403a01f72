"""Scale-out vehicle links end to end on the real Redis: a flying mock on loopback UDP, a real
`gcs-planner vehicles` subprocess that alone opens its link, and an API replica (uvicorn in a
thread, `GCS_PLANNER_BROKER_URL` set) that never does, on SQLite and on PostgreSQL.

The state and track reach the replica through Redis (the event stream announces every change);
commands go through the vehicle's queue and answer exactly as in embedded mode (200, 409); an
upload run by the vehicles process ends verified on the vehicle; and a killed vehicles process
shows as "link down" (not a stale "open") until another one takes the vehicle over.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest

from gcs_planner.api.main import create_app
from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRepository
from mission.formats.waypoints import write_waypoints
from mission.items import Frame, MissionItem, renumber
from mission.mock import MockAutopilot
from tests import services
from tests.e2e.support import ServerThread, poll
from tests.gcs_planner.api.support import make_settings, plan_body
from tests.gcs_planner.distributed.vehicles_support import VehiclesCommand
from tests.gcs_planner.vehicles.support import EventRecorder, unannounced_changes, wait_for

DOWN_S = 10.0  # the state key's TTL is 2 s: a dead process shows as down well within this
LINK_UP = 'gcs_planner_vehicle_link_up{vehicle="uav"}'


@dataclass
class Deployment:
    settings: Settings
    mock: MockAutopilot
    vehicles: VehiclesCommand
    client: httpx.Client
    base_url: str
    folder: Path


def _require_redis() -> None:
    reason = services.redis_unreachable_reason()
    if reason is not None:
        if services.services_required():
            pytest.fail(f"{reason} ({services.REQUIRE_ENV}=1: services must be up)")
        pytest.skip(reason)


@pytest.fixture(scope="module", params=services.BACKENDS)
def deployment(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Deployment]:
    _require_redis()
    backend: str = request.param
    folder = tmp_path_factory.mktemp(f"scale-out-{backend}")
    if backend == "postgresql":
        database = services.create_database(request.getfixturevalue("postgres_session"))
    else:
        database = str(folder / "gcs-planner.sqlite")
    prefix = services.new_redis_prefix()
    try:
        with MockAutopilot("udpin:127.0.0.1:0") as mock:
            settings = make_settings(
                folder,
                database_url=database,
                broker_url=services.redis_url(),
                redis_prefix=prefix,
                vehicles=[VehicleConfig(name="uav", url=mock.connect_url)],
                command_timeout_s=0.3,
                command_retries=1,
                upload_timeout_s=2.0,
            )
            schema = Database(database)
            schema.create_schema()  # before two processes would race to do it
            schema.dispose()
            vehicles = VehiclesCommand(settings, folder / "vehicles.log").start()
            running: Deployment | None = None
            try:
                with (
                    ServerThread(create_app(settings)) as server,
                    httpx.Client(base_url=server.base_url, timeout=30.0) as client,
                ):
                    running = Deployment(settings, mock, vehicles, client, server.base_url, folder)
                    yield running
            finally:
                (running.vehicles if running is not None else vehicles).stop()  # a test may
                # have replaced the first one
    finally:
        services.delete_redis_keys(prefix)


def vehicle(client: httpx.Client) -> dict[str, Any]:
    response = client.get("/v1/vehicles/uav")
    assert response.status_code == 200, response.text
    body: dict[str, Any] = response.json()
    return body


def command(client: httpx.Client, name: str) -> httpx.Response:
    return client.post("/v1/vehicles/uav/commands", json={"command": name})


def link_up_metric(client: httpx.Client) -> float:
    line = next(
        line for line in client.get("/metrics").text.splitlines() if line.startswith(LINK_UP)
    )
    return float(line.split()[-1])


def test_state_and_track_reach_an_api_replica_through_redis(deployment: Deployment) -> None:
    client = deployment.client
    detail = wait_for(
        lambda: vehicle(client), lambda b: b["state"]["connected"] and b["state"]["position"]
    )
    assert detail["link"]["open"] is True and detail["link"]["opens"] >= 1
    assert detail["state"]["autopilot"] == "ardupilotmega"
    port = str(deployment.mock.address[1])
    assert port not in str(detail)  # the connection string stays out, as in embedded mode
    assert link_up_metric(client) == 1.0

    track = wait_for(
        lambda: client.get("/v1/vehicles/uav/track").json(), lambda t: len(t["points"]) >= 3
    )
    assert track["capacity"] == 6000
    times = [point["t_s"] for point in track["points"]]
    assert times == sorted(times)
    newer = wait_for(
        lambda: client.get("/v1/vehicles/uav/track", params={"since_s": times[-1]}).json(),
        lambda t: len(t["points"]) >= 1,
    )
    assert all(point["t_s"] > times[-1] for point in newer["points"])

    with EventRecorder(deployment.base_url, "/v1/vehicles/uav/events") as recorder:
        assert command(client, "arm").status_code == 200
        wait_for(lambda: recorder.events, lambda events: events[-1][1]["armed"] is True)
        assert command(client, "disarm").status_code == 200
        wait_for(lambda: recorder.events, lambda events: events[-1][1]["armed"] is False)
    assert recorder.error is None
    changes = [data["changed"] for name, data in recorder.events if name == "change"]
    assert ["armed"] in changes or any("armed" in changed for changed in changes)
    assert unannounced_changes(recorder.events) == []


def test_commands_through_the_queue_answer_as_in_embedded_mode(deployment: Deployment) -> None:
    client = deployment.client
    wait_for(lambda: vehicle(client), lambda b: b["state"]["connected"])
    refused = command(client, "start")  # no mission to start
    assert refused.status_code == 409, refused.text
    assert refused.json() == {
        "detail": "MISSION_START refused: COMMAND_ACK FAILED",
        "result": "FAILED",
    }
    accepted = command(client, "arm")
    assert accepted.status_code == 200, accepted.text
    assert accepted.json() == {
        "vehicle": "uav",
        "command": "arm",
        "mav_command": "COMPONENT_ARM_DISARM",
        "result": "ACCEPTED",
        "attempts": 1,
        "via": "COMMAND_LONG",
    }
    wait_for(lambda: vehicle(client), lambda b: b["state"]["armed"] is True)
    assert command(client, "disarm").json()["result"] == "ACCEPTED"
    wait_for(lambda: vehicle(client), lambda b: b["state"]["armed"] is False)


def _stored_plan(deployment: Deployment) -> tuple[str, list[MissionItem]]:
    """A finished plan with a small mission, stored as a worker would have stored it."""
    lat, lon = deployment.mock.vehicle.sim.body.lat_deg, deployment.mock.vehicle.sim.body.lon_deg
    items = renumber(
        [
            MissionItem.home(lat, lon, 584.0),
            MissionItem.takeoff(lat, lon, 30.0, Frame.GLOBAL_RELATIVE_ALT),
            MissionItem.waypoint(lat + 0.001, lon, 30.0, Frame.GLOBAL_RELATIVE_ALT),
            MissionItem.waypoint(lat + 0.001, lon + 0.001, 30.0, Frame.GLOBAL_RELATIVE_ALT),
            MissionItem.return_to_launch(),
        ]
    )
    plan_id = uuid.uuid4().hex
    database = Database(deployment.settings.database)
    try:
        plans = PlanRepository(database)
        plans.create(plan_id, plan_body())
        plans.mark_running(plan_id)
        artifacts = {"mission.waypoints": write_waypoints(items).encode()}
        assert plans.finish(plan_id, JobStatus.FEASIBLE, {}, None, artifacts)
    finally:
        database.dispose()
    return plan_id, items


def test_an_upload_run_by_the_vehicles_process_ends_verified(deployment: Deployment) -> None:
    client = deployment.client
    wait_for(lambda: vehicle(client), lambda b: b["state"]["connected"])
    plan_id, items = _stored_plan(deployment)
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "uav"})
    assert response.status_code == 202, response.text
    upload = poll(client, f"/v1/uploads/{response.json()['id']}", {"verified", "failed"})
    assert upload["status"] == "verified", upload
    assert upload["readback"]["matches"] is True
    assert upload["readback"]["items_sent"] == len(items)
    onboard = deployment.mock.mission()
    assert [(i.command, i.x, i.y) for i in onboard[1:]] == [
        (i.command, i.x, i.y) for i in items[1:]
    ]


def test_a_dead_vehicles_process_shows_the_link_down_until_another_takes_over(
    deployment: Deployment,
) -> None:
    client = deployment.client
    wait_for(lambda: vehicle(client), lambda b: b["link"]["open"] and b["state"]["connected"])
    deployment.vehicles.kill()  # SIGKILL: it cannot withdraw its state

    down = wait_for(lambda: vehicle(client), lambda b: not b["link"]["open"], DOWN_S)
    assert down["state"]["connected"] is False
    assert "gcs-planner vehicles" in down["link"]["error"]
    assert link_up_metric(client) == 0.0
    refused = command(client, "arm")  # nobody would take the job: 503 at once, not a wait
    assert refused.status_code == 503, refused.text
    assert "gcs-planner vehicles" in refused.json()["detail"]
    assert refused.headers["Retry-After"] == "5"

    deployment.vehicles = VehiclesCommand(
        deployment.settings, deployment.folder / "vehicles-2.log"
    ).start()  # it waits for the dead one's claim on the vehicle to run out
    up = wait_for(lambda: vehicle(client), lambda b: b["link"]["open"] and b["state"]["connected"])
    assert up["state"]["armed"] is False
    assert command(client, "arm").status_code == 200
    assert command(client, "disarm").status_code == 200
