"""Admission of plans: `POST /v1/plans` answers 202 only for what the worker can plan.

Everything `gcs-planner plan` refuses before planning (start or goal off the grid, inside a
collision zone, outside the AGL band, absurd magnitudes) is a 422 naming the field, before
anything is stored or queued, and no internal exception text reaches the client.
"""

from __future__ import annotations

import copy
import io
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from tests.gcs_planner.api.support import make_settings, plan_body, scenario, wait_until

INTERNAL_TEXT = ("OverflowError", "IndexError", "strictly increasing", "Traceback", "Error:")


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = make_settings(tmp_path_factory.mktemp("admission"))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def plan_count(client: TestClient) -> int:
    total: int = client.get("/v1/plans").json()["total"]
    return total


def refused(client: TestClient, body: dict[str, Any]) -> dict[str, str]:
    """POST a plan that must be refused: 422, no internal text, nothing stored."""
    before = plan_count(client)
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 422, response.text
    assert not [text for text in INTERNAL_TEXT if text in response.text], response.text
    assert plan_count(client) == before
    return {error["field"]: error["msg"] for error in response.json()["detail"]}


def with_value(path: str, value: Any) -> dict[str, Any]:
    body = copy.deepcopy(plan_body())
    target = body["scenario"]
    *parents, last = path.split(".")
    for part in parents:
        target = target[part]
    target[last] = value
    return body


@pytest.mark.parametrize(
    ("path", "value", "reason"),
    [
        ("start.x_m", 5000.0, "5000.0 m is outside the terrain grid [0, 975.0] m"),
        ("goal.y_m", -1.0, "-1.0 m is outside the terrain grid [0, 975.0] m"),
        ("start.agl_m", 5.0, "5.0 m is outside the AGL band [20.0, 400.0] m"),
        ("goal.agl_m", 450.0, "450.0 m is outside the AGL band [20.0, 400.0] m"),
        ("start.x_m", 1e308, "Input should be less than or equal to 10000000"),
        ("terrain.synthetic.cell_size_m", 1e-300, "Input should be greater than or equal to 0.01"),
        ("terrain.synthetic.cell_size_m", 1e308, "Input should be less than or equal to 100000"),
        ("terrain.synthetic.base_m", 1e308, "Input should be less than or equal to 100000"),
        ("uav.max_agl_m", 1e308, "Input should be less than or equal to 100000"),
    ],
)
def test_what_the_worker_would_fail_is_422_naming_the_field(
    client: TestClient, path: str, value: Any, reason: str
) -> None:
    assert refused(client, with_value(path, value)) == {f"scenario.{path}": reason}


def test_a_start_inside_a_collision_zone_is_422(client: TestClient) -> None:
    body = with_value("threats", [{"x_m": 60.0, "y_m": 60.0, "radius_m": 30.0, "top_m": None}])
    errors = refused(client, body)
    assert list(errors) == ["scenario.start"]
    assert errors["scenario.start"].startswith("inside the collision zone of threats[0]")


def test_the_refusal_carries_the_plan_status_it_maps_to(client: TestClient) -> None:
    response = client.post("/v1/plans", json=with_value("goal.x_m", 2000.0))
    [error] = response.json()["detail"]
    assert error["type"] == "invalid_goal"
    assert error["loc"] == ["body", "scenario", "goal", "x_m"]


def test_a_stored_terrain_is_checked_too(client: TestClient) -> None:
    buffer = io.BytesIO()
    np.save(buffer, np.full((20, 40), 100.0))  # 1170 m x 570 m of 30 m cells
    response = client.post(
        "/v1/terrains", files={"file": ("flat.npy", buffer.getvalue())}, data={"cell_size_m": 30}
    )
    assert response.status_code == 201, response.text
    body = plan_body(scenario=scenario({"id": response.json()["id"]}))
    errors = refused(client, body)  # the default goal (900, 900) is north of the 570 m grid
    assert errors == {"scenario.goal.y_m": "900.0 m is outside the terrain grid [0, 570.0] m"}
    body["scenario"]["goal"] = {"x_m": 800.0, "y_m": 500.0, "agl_m": 30.0}
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    final = {"feasible", "infeasible", "failed", "cancelled"}
    done = wait_until(
        lambda: client.get(f"/v1/plans/{plan_id}").json(), lambda b: b["status"] in final
    )
    assert done["status"] == "feasible", done["error"]


def test_what_is_admitted_is_planned(client: TestClient) -> None:
    response = client.post("/v1/plans", json=plan_body())
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    final = {"feasible", "infeasible", "failed", "cancelled"}
    done = wait_until(
        lambda: client.get(f"/v1/plans/{plan_id}").json(), lambda b: b["status"] in final
    )
    assert done["status"] == "feasible", done["error"]
