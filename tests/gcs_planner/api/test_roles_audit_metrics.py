"""Named tokens with roles (every write route tried with each role), the audit trail (one row per
write) and `GET /metrics`, on the in-process app with a real worker and a real database."""

from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.api.roles import hash_token
from tests.gcs_planner.api.support import make_settings, plan_body, wait_until

TOKENS = {"viewer": "v-token-1", "planner": "p-token-2", "operator": "o-token-3"}
ALL_ROLES_TOKEN = "the-single-api-token"


def auth(token: str | None) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"} if token else {}


def write_tokens_file(folder: Path) -> Path:
    path = folder / "tokens.toml"
    lines = []
    for role, token in TOKENS.items():
        lines += ["[[tokens]]", f'name = "{role}-user"', f'sha256 = "{hash_token(token)}"']
        lines += [f'roles = ["{role}"]', ""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    folder = tmp_path_factory.mktemp("roles")
    settings = make_settings(
        folder, tokens_file=write_tokens_file(folder), api_token=ALL_ROLES_TOKEN
    )
    with TestClient(create_app(settings), raise_server_exceptions=False) as test_client:
        yield test_client


def npy_file() -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.full((8, 8), 100.0))
    return buffer.getvalue()


def finished_plan(client: TestClient) -> str:
    response = client.post("/v1/plans", json=plan_body(), headers=auth(TOKENS["planner"]))
    assert response.status_code == 202, response.text
    plan_id: str = response.json()["id"]
    wait_until(
        lambda: client.get(f"/v1/plans/{plan_id}", headers=auth(TOKENS["viewer"])).json(),
        lambda body: body["status"] not in ("queued", "running"),
    )
    return plan_id


def write_requests(plan_id: str) -> dict[str, tuple[str, str, dict[str, Any]]]:
    """Every write route, with a request that the route itself would refuse (422/404/409) or
    accept: what matters here is whether the gate let it through."""
    return {
        "planner:terrain": (
            "POST",
            "/v1/terrains",
            {"files": {"file": ("t.npy", npy_file())}, "data": {"cell_size_m": "10"}},
        ),
        "planner:plan": ("POST", "/v1/plans", {"json": {"scenario": "not a scenario"}}),
        "planner:cancel": ("DELETE", f"/v1/plans/{plan_id}", {}),
        "operator:upload": (
            "POST",
            f"/v1/plans/{plan_id}/uploads",
            {"json": {"vehicle": "nobody"}},
        ),
        "operator:command": ("POST", "/v1/vehicles/nobody/commands", {"json": {"command": "?"}}),
    }


def audit_rows(client: TestClient, **params: Any) -> dict[str, Any]:
    response = client.get("/v1/audit", params=params, headers=auth(TOKENS["operator"]))
    assert response.status_code == 200, response.text
    body: dict[str, Any] = response.json()
    return body


def test_every_write_route_with_each_role(client: TestClient) -> None:
    plan_id = finished_plan(client)
    before = audit_rows(client)["total"]
    tried = 0
    for key, (method, path, kwargs) in write_requests(plan_id).items():
        needed = key.split(":")[0]
        for role, token in TOKENS.items():
            response = client.request(method, path, headers=auth(token), **kwargs)
            tried += 1
            if role == needed:
                assert response.status_code not in (401, 403), (key, role, response.text)
            else:
                assert response.status_code == 403, (key, role, response.text)
                assert needed in response.json()["detail"]
        for token in (None, "wrong-token"):
            response = client.request(method, path, headers=auth(token), **kwargs)
            tried += 1
            assert response.status_code == 401, (key, token)
        response = client.request(method, path, headers=auth(ALL_ROLES_TOKEN), **kwargs)
        tried += 1
        assert response.status_code not in (401, 403), (key, "api token", response.text)
    trail = audit_rows(client, limit=500)
    assert trail["total"] - before == tried  # one row per write, refused or not
    newest = trail["items"][:tried]
    assert {row["actor"] for row in newest} == {
        "viewer-user",
        "planner-user",
        "operator-user",
        "anonymous",
        "api-token",
    }
    refused = [row for row in newest if row["outcome"] == "refused"]
    assert len(refused) == 5 * (2 + 2)  # two other roles and two bad tokens per route
    # the vehicle of an upload is in its body, which the gate never reads for a refused request
    uploads = [row for row in newest if row["action"] == "upload.create"]
    assert {row["vehicle"] for row in uploads if row["outcome"] != "refused"} == {"nobody"}
    commands = [row for row in newest if row["action"] == "vehicle.command"]
    assert commands and all(row["vehicle"] == "nobody" for row in commands)
    assert audit_rows(client, vehicle="nobody", limit=500)["total"] >= len(commands) + 2
    assert TOKENS["operator"] not in str(trail) and ALL_ROLES_TOKEN not in str(trail)


def test_reads_need_a_token_and_the_audit_needs_an_operator(
    client: TestClient, api_backend: str
) -> None:
    assert client.app.state.service.db.is_sqlite == (api_backend == "sqlite")  # type: ignore[attr-defined]
    assert client.get("/v1/plans").status_code == 401
    assert client.get("/v1/plans", headers=auth(TOKENS["viewer"])).status_code == 200
    assert client.get("/healthz").status_code == 200
    assert client.get("/v1/audit", headers=auth(TOKENS["viewer"])).status_code == 403
    assert client.get("/v1/audit", headers=auth(TOKENS["planner"])).status_code == 403
    assert client.get("/v1/audit").status_code == 401
    assert client.get("/v1/audit", headers=auth(ALL_ROLES_TOKEN)).status_code == 200
    assert (
        client.get("/v1/audit", params={"limit": 0}, headers=auth(TOKENS["operator"])).status_code
        == 422
    )


def test_metrics_in_the_prometheus_text_format(client: TestClient) -> None:
    plan_id = finished_plan(client)
    created = client.post(
        f"/v1/plans/{plan_id}/uploads", json={"vehicle": "nobody"}, headers=auth(TOKENS["operator"])
    )
    assert created.status_code == 202, created.text
    upload_id = created.json()["id"]
    wait_until(
        lambda: client.get(f"/v1/uploads/{upload_id}", headers=auth(TOKENS["viewer"])).json(),
        lambda body: body["status"] in ("verified", "failed"),
    )
    response = client.get("/metrics")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/plain")
    text = response.text
    assert 'gcs_planner_plan_queue_depth{status="queued"}' in text
    assert 'gcs_planner_plan_outcomes_total{algorithm="ipso",status="feasible"}' in text
    assert 'gcs_planner_plan_duration_seconds_count{algorithm="ipso"}' in text
    assert 'gcs_planner_upload_outcomes_total{outcome="timed_out",vehicle="nobody"}' in text
    assert 'gcs_planner_vehicle_link_up{vehicle="nobody"}' in text
    assert 'route="/v1/plans/{plan_id}/uploads"' in text  # the template, never the raw path
    assert plan_id not in text


def test_a_bad_tokens_file_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "tokens.toml"
    path.write_text('[[tokens]]\nname = "a"\nsha256 = "plain-token"\nroles = ["viewer"]\n')
    with pytest.raises(ValueError, match=r"tokens_file: .*tokens\.0\.sha256") as caught:
        create_app(make_settings(tmp_path, tokens_file=path))
    assert "plain-token" not in str(caught.value)
