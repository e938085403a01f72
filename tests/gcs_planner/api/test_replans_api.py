"""The re-plan routes in-process, where no vehicle flies: every refusal names its cause (404
unknown plan or vehicle, 409 never uploaded or not flying, 422 bad threats, indices and
budgets), the routes need the operator role, and a re-plan left queued by a previous run is
failed on restart instead of being planned as a normal plan."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.api.models import PlanCreate
from gcs_planner.api.roles import Role, write_route
from gcs_planner.api.service import Service
from gcs_planner.core.config import VehicleConfig
from gcs_planner.storage.uploads import UploadOutcome
from mission.mock import MockAutopilot
from tests.gcs_planner.api.support import free_udp_port, make_settings, plan_body
from tests.gcs_planner.vehicles.support import wait_for

THREAT = {"x_m": 400.0, "y_m": 400.0, "radius_m": 50.0}


@pytest.fixture
def app(tmp_path: Path) -> Iterator[tuple[TestClient, Service]]:
    vehicles = [
        VehicleConfig(name="uav", url=f"udpout:127.0.0.1:{free_udp_port()}"),
        VehicleConfig(name="other", url=f"udpout:127.0.0.1:{free_udp_port()}"),
    ]
    application = create_app(make_settings(tmp_path, vehicles=vehicles))
    with TestClient(application) as client:
        yield client, application.state.service


def stored_plan(service: Service, uploaded_to: str | None = None) -> str:
    """A plan record (stored as the service stores one), verified on `uploaded_to` if given."""
    plan_id = uuid.uuid4().hex
    service.plans.create(plan_id, PlanCreate.model_validate(plan_body()).model_dump(mode="json"))
    if uploaded_to is not None:
        upload_id = uuid.uuid4().hex
        service.uploads.create(upload_id, plan_id, uploaded_to)
        service.uploads.mark_running(upload_id)
        service.uploads.finish(upload_id, UploadOutcome(verified=True, items_sent=5))
    return plan_id


def replan(client: TestClient, plan_id: str, **body: Any) -> Any:
    return client.post(f"/v1/plans/{plan_id}/replans", json={"vehicle": "uav", **body})


def test_a_replan_of_an_unknown_plan_or_vehicle_is_404(app: tuple[TestClient, Service]) -> None:
    client, service = app
    missing = replan(client, "f" * 32, add_threats=[THREAT])
    assert missing.status_code == 404 and "no plan" in missing.json()["detail"]
    plan_id = stored_plan(service, uploaded_to="uav")
    unknown = client.post(
        f"/v1/plans/{plan_id}/replans", json={"vehicle": "ghost", "add_threats": [THREAT]}
    )
    assert unknown.status_code == 404
    assert unknown.json()["detail"] == "no configured vehicle 'ghost'"
    threats = client.post("/v1/vehicles/ghost/threats", json={"threats": [THREAT]})
    assert threats.status_code == 404 and "ghost" in threats.json()["detail"]


def test_a_plan_never_uploaded_to_that_vehicle_is_409(app: tuple[TestClient, Service]) -> None:
    client, service = app
    never = stored_plan(service)
    elsewhere = stored_plan(service, uploaded_to="other")
    for plan_id in (never, elsewhere):
        response = replan(client, plan_id, add_threats=[THREAT])
        assert response.status_code == 409, response.text
        assert response.json()["detail"] == (
            f"plan {plan_id} was never uploaded (verified) to vehicle 'uav'"
        )
    assert service.plans.page(10, 0)[1] == 2  # nothing was stored for the refusals


def test_threats_for_a_vehicle_with_no_uploaded_plan_are_409(
    app: tuple[TestClient, Service],
) -> None:
    client, service = app
    stored_plan(service, uploaded_to="other")
    response = client.post("/v1/vehicles/uav/threats", json={"threats": [THREAT]})
    assert response.status_code == 409
    assert response.json()["detail"] == "no plan was uploaded (verified) to vehicle 'uav'"


def test_a_vehicle_that_is_not_flying_is_409(app: tuple[TestClient, Service]) -> None:
    client, service = app
    plan_id = stored_plan(service, uploaded_to="uav")  # uploaded, but the vehicle is silent
    response = replan(client, plan_id, add_threats=[THREAT])
    assert response.status_code == 409
    assert response.json()["detail"] == "vehicle 'uav' is not flying: no heartbeat from it"
    threats = client.post("/v1/vehicles/uav/threats", json={"threats": [THREAT]})
    assert threats.status_code == 409 and "is not flying" in threats.json()["detail"]


def test_a_vehicle_on_the_ground_is_not_flying(tmp_path: Path) -> None:
    with MockAutopilot("udpin:127.0.0.1:0") as mock:
        vehicles = [VehicleConfig(name="uav", url=mock.connect_url)]
        application = create_app(make_settings(tmp_path, vehicles=vehicles))
        with TestClient(application) as client:
            service: Service = application.state.service
            plan_id = stored_plan(service, uploaded_to="uav")
            wait_for(lambda: client.get("/v1/vehicles/uav").json()["state"]["connected"], bool)
            response = replan(client, plan_id, add_threats=[THREAT])
            threats = client.post("/v1/vehicles/uav/threats", json={"threats": [THREAT]})
    assert response.status_code == 409
    assert response.json()["detail"] == "vehicle 'uav' is not flying: it is disarmed"
    assert threats.status_code == 409 and "it is disarmed" in threats.json()["detail"]
    assert service.plans.page(10, 0)[1] == 1  # no re-plan was stored


@pytest.mark.parametrize(
    ("route", "body", "field"),
    [
        ("replans", {"add_threats": [{**THREAT, "radius_m": -5.0}]}, "add_threats[0].radius_m"),
        (
            "replans",
            {"add_threats": [THREAT, {**THREAT, "radius_m": 0}]},
            "add_threats[1].radius_m",
        ),
        ("replans", {"add_threats": [{**THREAT, "x_m": "east"}]}, "add_threats[0].x_m"),
        ("replans", {"add_threats": [THREAT], "particles": 10_000}, "particles"),
        ("replans", {"remove_threats": [-1]}, "remove_threats[0]"),
        ("replans", {}, "add_threats"),
        ("replans", {"remove_threats": [5]}, "remove_threats[0]"),
        ("replans", {"add_threats": [THREAT] * 4}, "add_threats"),
        ("replans", {"add_threats": [THREAT], "budget_s": 1}, "budget_s"),
        ("threats", {"threats": [{**THREAT, "radius_m": -1.0}]}, "threats[0].radius_m"),
        ("threats", {"threats": []}, "threats"),
    ],
)
def test_bad_input_is_422_naming_the_field(
    app: tuple[TestClient, Service], route: str, body: dict[str, Any], field: str
) -> None:
    client, service = app
    plan_id = stored_plan(service, uploaded_to="uav")
    if route == "replans":
        response = replan(client, plan_id, **body)
    else:
        response = client.post("/v1/vehicles/uav/threats", json=body)
    assert response.status_code == 422, response.text
    assert field in [error["field"] for error in response.json()["detail"]], response.text
    assert "Traceback" not in response.text


def test_the_plan_last_verified_on_a_vehicle_is_the_one_checked(
    app: tuple[TestClient, Service],
) -> None:
    _, service = app
    first = stored_plan(service, uploaded_to="uav")
    second = stored_plan(service, uploaded_to="uav")
    failed = stored_plan(service)
    upload_id = uuid.uuid4().hex
    service.uploads.create(upload_id, failed, "uav")
    service.uploads.finish(upload_id, UploadOutcome(verified=False, error="refused"))
    last = service.uploads.last_verified("uav")
    assert last is not None and last.plan_id == second
    of_first = service.uploads.last_verified("uav", first)
    assert of_first is not None and of_first.plan_id == first
    assert service.uploads.last_verified("uav", failed) is None
    assert service.uploads.last_verified("other") is None


def test_the_replan_routes_need_the_operator_role() -> None:
    assert write_route("POST", "/v1/plans/abc/replans") == ("plan.replan", Role.OPERATOR, None)
    assert write_route("POST", "/v1/vehicles/uav/threats") == (
        "vehicle.threats",
        Role.OPERATOR,
        "uav",
    )


def test_a_replan_left_queued_fails_on_restart_and_other_plans_are_requeued(
    tmp_path: Path,
) -> None:
    settings = make_settings(tmp_path)
    service = Service(settings, job=_never_run)
    service.db.create_schema()
    plain = stored_plan(service)
    stale = uuid.uuid4().hex
    service.plans.create(stale, {**plan_body(), "replan": {"replan_of": plain}})
    requeue = service.replans.settle_after_restart(service.plans.recover_after_restart())
    assert [record.id for record in requeue] == [plain]
    failed = service.plans.get(stale)
    assert failed is not None and failed.status == "failed"
    assert failed.error is not None and "re-plan" in failed.error
    service.replans.stop()


def _never_run(payload: dict[str, Any], progress: Any) -> Any:
    raise AssertionError("no plan job runs in this test")
