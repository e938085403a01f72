"""Re-planning through the whole service: a real uvicorn server whose live link reaches a flying
mock autopilot over loopback UDP, on both profiles, at speed-up 50.

A plan is planned, uploaded (verified) and flown through the service. A threat reported off the
remaining path changes nothing (200 `not_needed`); a pop-up threat ahead re-planned with
`POST /v1/plans/{id}/replans` is flown around (the mock's track CSV) to the goal, and the new
plan is a normal plan record with its exports; a reported threat enclosing the vehicle ends
`infeasible` and the vehicle holds (the default policy).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from gcs_planner.api.main import create_app
from gcs_planner.core.config import Profile, VehicleConfig
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.replan.conflict import Cylinder
from mission.formats.waypoints import read_waypoints
from mission.mock import MockAutopilot
from tests.e2e.support import ServerThread, east_of_home_m, poll, vehicle_state, wait_ready
from tests.gcs_planner.api.support import free_udp_port, make_settings, plan_body
from tests.gcs_planner.replan.flights import min_clearance_m, track_local
from tests.gcs_planner.replan.scenes import GOAL_M, START_X_M, START_Y_M, scenario_data
from tests.gcs_planner.vehicles.support import wait_for

pytestmark = pytest.mark.e2e
SPEEDUP = 50.0
SPEED_M_S = 8.0  # 400 m of flight a wall second
FLIGHT_WALL_S = 40.0
HOLD_MODES = {"BRAKE", "LOITER"}
MISSION_MODES = {"AUTO", "MISSION"}
FINAL = {"feasible", "infeasible", "failed", "cancelled"}
TIMELINE = ("requested_at", "position_at", "planned_at", "uploaded_at", "active_at")


@pytest.fixture(params=["ardupilot", "px4"])
def service(
    request: pytest.FixtureRequest, tmp_path: Path
) -> Iterator[tuple[httpx.Client, str, int]]:
    profile: Profile = request.param
    port = free_udp_port()
    vehicle = VehicleConfig(
        name="uav", url=f"udpout:127.0.0.1:{port}", profile=profile, time_scale=SPEEDUP
    )
    settings = make_settings(
        tmp_path, upload_timeout_s=2.0, command_timeout_s=0.3, command_retries=2,
        vehicles=[vehicle],
    )  # fmt: skip
    with (
        ServerThread(create_app(settings)) as server,
        httpx.Client(base_url=server.base_url, timeout=30.0) as client,
    ):
        wait_ready(client)
        yield client, profile, port


@contextmanager
def flying(
    client: httpx.Client, profile: str, port: int, tmp_path: Path
) -> Iterator[tuple[MockAutopilot, str, Path]]:
    """Plan the flat scenario through the service, upload it to a mock over the live link and
    fly it: the mock, the plan id and the mock's track CSV, once the vehicle is 200 m out."""
    mission = {"autopilot": profile, "alt_frame": "relative", "speed_m_s": SPEED_M_S, "end": "land"}
    body = plan_body(scenario=scenario_data(), mission=mission, particles=30, iterations=10)
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    plan = poll(client, f"/v1/plans/{plan_id}", FINAL)
    assert plan["status"] == "feasible", plan
    home = read_waypoints(client.get(f"/v1/plans/{plan_id}/mission.waypoints").text)[0]
    track = tmp_path / f"{profile}-track.csv"
    with MockAutopilot(
        f"udpin:127.0.0.1:{port}", profile=profile, home=(home.lat_deg, home.lon_deg, home.z),
        speedup=SPEEDUP, track_path=track,
    ) as autopilot:  # fmt: skip
        wait_for(lambda: vehicle_state(client), lambda s: s["connected"])
        response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "uav"})
        assert response.status_code == 202, response.text
        upload = poll(client, f"/v1/uploads/{response.json()['id']}", {"verified", "failed"})
        assert upload["status"] == "verified", upload
        for name in ("arm", "start"):
            response = client.post("/v1/vehicles/uav/commands", json={"command": name})
            assert response.status_code == 200, response.text
        wait_for(lambda: vehicle_state(client), lambda s: east_of_home_m(s) > 200, FLIGHT_WALL_S)
        yield autopilot, plan_id, track


def threat_json(threat: Cylinder) -> dict[str, Any]:
    return {"x_m": threat.x_m, "y_m": threat.y_m, "radius_m": threat.radius_m}


def x_of(state: dict[str, Any]) -> float:
    return START_X_M + east_of_home_m(state)


def test_a_threat_off_the_path_is_not_needed_and_one_ahead_is_flown_around(
    service: tuple[httpx.Client, str, int], tmp_path: Path
) -> None:
    client, profile, port = service
    scenario = parse_scenario(scenario_data())
    with flying(client, profile, port, tmp_path) as (autopilot, plan_id, track_path):
        before = (autopilot.uploads_accepted, autopilot.mission())
        off_path = Cylinder(1700.0, START_Y_M + 600.0, 200.0)  # beside the leg
        behind = Cylinder(420.0, START_Y_M, 40.0)  # already flown past
        answer = client.post(
            "/v1/vehicles/uav/threats",
            json={"threats": [threat_json(off_path), threat_json(behind)]},
        )
        assert answer.status_code == 200, answer.text
        assert answer.json()["outcome"] == "not_needed" and answer.json()["plan_id"] == plan_id
        assert (autopilot.uploads_accepted, autopilot.mission()) == before  # untouched
        assert vehicle_state(client)["mode"] in MISSION_MODES

        ahead = Cylinder(x_of(vehicle_state(client)) + 1000.0, START_Y_M, 150.0)
        response = client.post(
            f"/v1/plans/{plan_id}/replans",
            json={"vehicle": "uav", "add_threats": [threat_json(ahead)], "upload": True},
        )
        assert response.status_code == 202, response.text
        assert response.json()["status"] == "queued"
        new_id = response.json()["id"]
        replan = poll(client, f"/v1/plans/{new_id}", FINAL)
        assert replan["status"] == "feasible", replan
        assert autopilot.uploads_accepted == before[0] + 1
        landed = wait_for(
            lambda: vehicle_state(client), lambda s: s["armed"] is False, FLIGHT_WALL_S
        )

    report = replan["report"]
    assert report["outcome"] == "rerouted", report
    assert report["replan_of"] == plan_id
    assert 0 <= report["from_position"]["age_s"] < 1.0
    times = [datetime.fromisoformat(report["timeline"][name]) for name in TIMELINE]
    requested, position, *after = times
    assert after == sorted(after) and requested <= after[0]
    # the latest report is used without waiting for the next: it may have come before the request
    assert position <= after[0] and (requested - position).total_seconds() < 1.0
    assert replan["request"]["scenario"]["threats"][-1]["x_m"] == ahead.x_m
    # a normal plan record: its exports download
    waypoints = client.get(f"/v1/plans/{new_id}/mission.waypoints")
    assert waypoints.status_code == 200 and len(read_waypoints(waypoints.text)) > 2
    assert client.get(f"/v1/plans/{new_id}/path.geojson").status_code == 200
    # it flew around the threat and landed at the goal
    track = track_local(track_path, scenario)
    airborne = track[track[:, 2] > 584.5]
    assert min_clearance_m(airborne, [ahead], scenario.uav.diameter_m) > 0
    assert np.hypot(track[-1, 0] - GOAL_M[0], track[-1, 1] - GOAL_M[1]) < 5.0
    assert landed["armed"] is False


def test_a_threat_enclosing_the_vehicle_is_infeasible_and_the_vehicle_holds(
    service: tuple[httpx.Client, str, int], tmp_path: Path
) -> None:
    client, profile, port = service
    with flying(client, profile, port, tmp_path) as (autopilot, plan_id, _):
        around = Cylinder(x_of(vehicle_state(client)) + 20.0, START_Y_M, 300.0)
        answer = client.post("/v1/vehicles/uav/threats", json={"threats": [threat_json(around)]})
        assert answer.status_code == 202, answer.text
        assert answer.json()["outcome"] == "replanning" and answer.json()["plan_id"] == plan_id
        replan = poll(client, f"/v1/plans/{answer.json()['id']}", FINAL)
        held = wait_for(lambda: vehicle_state(client), lambda s: s["mode"] in HOLD_MODES, 5.0)
        body = autopilot.vehicle.sim.body
        here = (body.lat_deg, body.lon_deg)
        time.sleep(0.3)  # 15 vehicle seconds
        body = autopilot.vehicle.sim.body
        still = (body.lat_deg, body.lon_deg)
    assert replan["status"] == "infeasible", replan
    report = replan["report"]
    assert report["outcome"] == "infeasible" and "inside the collision zone" in report["reason"]
    assert replan["error"] == report["reason"]
    assert report["policy_applied"] == "hold" and report["held"] is True
    assert report["replan_of"] == plan_id and report["timeline"]["active_at"] is None
    assert held["mode"] in HOLD_MODES and still == here
