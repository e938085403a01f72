"""Configuration stays out of read routes: `GET /v1/uploads/{id}` (no token needed) never shows
the vehicle's connection URL, which `GET /v1/vehicles` hides too."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.core.config import VehicleConfig
from gcs_planner.jobs.uploads import CONNECTION_REDACTED, redact_connection
from gcs_planner.storage.uploads import UploadOutcome
from tests.gcs_planner.api.support import free_tcp_port, make_settings, plan_body, wait_until

PORT = free_tcp_port()  # nothing listens: the link cannot be opened
CLOSED_URL = f"tcp:127.0.0.1:{PORT}"


@pytest.mark.parametrize(
    "url",
    [
        "udpout:10.1.2.3:14550",
        "udp:192.168.7.9:14551",
        "tcp:vehicle.example.net:5760",
        "/dev/ttyACM0,921600",
    ],
)
def test_every_part_of_a_connection_string_is_redacted(url: str) -> None:
    address = url.partition(":")[2] or url.split(",")[0]
    text = f"cannot open {url!r} ({address}; as pymavlink: udpin:{address}): refused"
    redacted = redact_connection(text, url)
    assert CONNECTION_REDACTED in redacted and "refused" in redacted
    assert address not in redacted and url not in redacted
    host = address.rpartition(":")[0]
    assert not host or host not in redacted


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    vehicles = [VehicleConfig(name="closed", url=CLOSED_URL)]
    settings = make_settings(tmp_path_factory.mktemp("redaction"), vehicles=vehicles)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def feasible_plan(client: TestClient) -> str:
    response = client.post("/v1/plans", json=plan_body())
    assert response.status_code == 202, response.text
    plan_id = str(response.json()["id"])
    done = wait_until(
        lambda: client.get(f"/v1/plans/{plan_id}").json(),
        lambda b: b["status"] not in {"queued", "running"},
    )
    assert done["status"] == "feasible", done["error"]
    return plan_id


def assert_no_connection(upload: dict[str, Any]) -> None:
    text = str(upload)
    assert CLOSED_URL not in text and "127.0.0.1" not in text and str(PORT) not in text


def test_a_failed_upload_does_not_show_the_vehicle_url(client: TestClient) -> None:
    plan_id = feasible_plan(client)
    response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "closed"})
    assert response.status_code == 202, response.text
    upload = wait_until(
        lambda: client.get(f"/v1/uploads/{response.json()['id']}").json(),
        lambda b: b["status"] == "failed",
    )
    assert upload["error"].startswith(f"cannot open '{CONNECTION_REDACTED}'"), upload
    assert_no_connection(upload)
    service: Any = client.app.state.service  # type: ignore[attr-defined]
    stored = service.uploads.get(upload["id"])
    assert CLOSED_URL not in (stored.error or "")  # redacted when stored, too


def test_an_error_stored_before_redaction_is_redacted_when_shown(client: TestClient) -> None:
    plan_id = feasible_plan(client)
    service: Any = client.app.state.service  # type: ignore[attr-defined]
    service.uploads.create("old-upload", plan_id, "closed")
    raw = f"cannot open {CLOSED_URL!r}: [Errno 111] Connection refused"
    service.uploads.finish("old-upload", UploadOutcome(verified=False, error=raw))
    upload = client.get("/v1/uploads/old-upload").json()
    assert upload["status"] == "failed" and "Connection refused" in upload["error"]
    assert_no_connection(upload)
