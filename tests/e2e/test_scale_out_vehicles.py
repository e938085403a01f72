"""Scale-out mode end to end with real processes on loopback: two API replicas (`gcs-planner
serve`, uvicorn), a `gcs-planner worker`, `gcs-planner vehicles` (the only process with a link
to the vehicle), a flying mock (speed-up 50), PostgreSQL and Redis.

A plan posted to one replica is run by the worker and uploaded (verified) through the vehicles
process; the vehicle is armed, started and followed through the other replica; a threat
reported beside the path is `not_needed` (the vehicles process read the mission it flies); a
pop-up threat ahead re-planned with `POST /v1/plans/{id}/replans` ends `rerouted` (its events
in the plan's Redis stream), and the vehicle flies around it to the goal and lands.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
import redis

from gcs_planner.core.config import Settings, VehicleConfig
from gcs_planner.distributed.names import Names
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.replan.conflict import Cylinder
from gcs_planner.storage.db import Database
from mission.formats.waypoints import read_waypoints
from mission.mock import MockAutopilot
from tests import services
from tests.e2e.support import east_of_home_m, poll, vehicle_state, wait_ready
from tests.gcs_planner.api.support import free_tcp_port, free_udp_port, plan_body
from tests.gcs_planner.distributed.plan_cluster import scale_settings, workers
from tests.gcs_planner.distributed.vehicles_support import (
    REPO,
    VehiclesCommand,
    settings_env,
    write_vehicles_file,
)
from tests.gcs_planner.replan.flights import min_clearance_m, track_local
from tests.gcs_planner.replan.scenes import GOAL_M, START_X_M, START_Y_M, scenario_data
from tests.gcs_planner.vehicles.support import wait_for

pytestmark = pytest.mark.e2e
SPEEDUP = 50.0
SPEED_M_S = 8.0  # 400 m of flight a wall second
FLIGHT_WALL_S = 40.0
FINAL = {"feasible", "infeasible", "failed", "cancelled"}
START_S = 60.0


@contextlib.contextmanager
def api_replica(settings: Settings, folder: Path) -> Iterator[httpx.Client]:
    """`gcs-planner serve` on a free port with the scale-out settings, ready."""
    port = free_tcp_port()
    env = {
        **settings_env(settings),
        "GCS_PLANNER_VEHICLES_FILE": str(write_vehicles_file(settings, folder / "vehicles.json")),
    }
    command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(port)]
    log = (folder / f"api-{port}.log").open("ab")
    process = subprocess.Popen(
        [*command, "--log-level", "warning"], cwd=REPO, env=env, stdout=log,
        stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30.0) as client:
            wait_for(lambda: _answers(client) or process.poll() is not None, bool, START_S)
            assert process.poll() is None, (folder / f"api-{port}.log").read_text()
            wait_ready(client)
            yield client
    finally:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGTERM)
        try:
            process.wait(30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(30)
        log.close()


def _answers(client: httpx.Client) -> bool:
    try:
        return client.get("/healthz").status_code == 200
    except httpx.TransportError:
        return False


@pytest.fixture
def deployment(
    tmp_path: Path, redis_prefix: str, postgres_session: str
) -> Iterator[tuple[httpx.Client, httpx.Client, Settings, int]]:
    port = free_udp_port()  # the mock is switched on later, on this port
    vehicle = VehicleConfig(
        name="uav", url=f"udpout:127.0.0.1:{port}", profile="ardupilot", time_scale=SPEEDUP
    )
    database = services.create_database(postgres_session)
    settings = scale_settings(
        tmp_path, database, redis_prefix, vehicles=[vehicle], upload_timeout_s=2.0,
        command_timeout_s=0.3, command_retries=2, sweep_interval_s=1.0,
    )  # fmt: skip
    schema = Database(database)
    schema.create_schema()
    schema.dispose()
    vehicles = VehiclesCommand(settings, tmp_path / "vehicles.log").start()
    try:
        with (
            workers(settings),
            api_replica(settings, tmp_path) as first,
            api_replica(settings, tmp_path) as second,
        ):
            yield first, second, settings, port
    finally:
        vehicles.stop()


def test_a_plan_is_flown_followed_and_rerouted_across_replicas(
    deployment: tuple[httpx.Client, httpx.Client, Settings, int], tmp_path: Path
) -> None:
    first, second, settings, port = deployment
    mission = {"autopilot": "ardupilot", "alt_frame": "relative", "speed_m_s": SPEED_M_S,
               "end": "land"}  # fmt: skip
    body = plan_body(scenario=scenario_data(), mission=mission, particles=30, iterations=10)
    response = first.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    plan = poll(second, f"/v1/plans/{plan_id}", FINAL)  # run by the worker, read on the other
    assert plan["status"] == "feasible", plan
    home = read_waypoints(first.get(f"/v1/plans/{plan_id}/mission.waypoints").text)[0]

    track_path = tmp_path / "track.csv"
    with MockAutopilot(
        f"udpin:127.0.0.1:{port}", profile="ardupilot", home=(home.lat_deg, home.lon_deg, home.z),
        speedup=SPEEDUP, track_path=track_path,
    ) as autopilot:  # fmt: skip
        wait_for(lambda: vehicle_state(second), lambda s: s["connected"])
        response = first.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "uav"})
        assert response.status_code == 202, response.text
        upload = poll(second, f"/v1/uploads/{response.json()['id']}", {"verified", "failed"})
        assert upload["status"] == "verified", upload
        for name in ("arm", "start"):
            response = second.post("/v1/vehicles/uav/commands", json={"command": name})
            assert response.status_code == 200, response.text
        flying = wait_for(
            lambda: vehicle_state(first), lambda s: east_of_home_m(s) > 200, FLIGHT_WALL_S
        )
        assert flying["mode"] == "AUTO"
        assert len(second.get("/v1/vehicles/uav/track").json()["points"]) > 10

        off_path = {"x_m": 1700.0, "y_m": START_Y_M + 600.0, "radius_m": 200.0}  # beside it
        answer = second.post("/v1/vehicles/uav/threats", json={"threats": [off_path]})
        assert answer.status_code == 200, answer.text  # its mission read through the queue
        assert answer.json()["outcome"] == "not_needed" and answer.json()["plan_id"] == plan_id

        ahead = Cylinder(START_X_M + east_of_home_m(vehicle_state(second)) + 1000.0,
                         START_Y_M, 150.0)  # fmt: skip
        threat = {"x_m": ahead.x_m, "y_m": ahead.y_m, "radius_m": ahead.radius_m}
        uploads_before = autopilot.uploads_accepted  # the mission, its fence and rally points
        response = second.post(
            f"/v1/plans/{plan_id}/replans",
            json={"vehicle": "uav", "add_threats": [threat], "upload": True},
        )
        assert response.status_code == 202, response.text
        replan = poll(first, f"/v1/plans/{response.json()['id']}", FINAL)
        assert replan["status"] == "feasible", replan
        assert autopilot.uploads_accepted == uploads_before + 1  # the new mission
        landed = wait_for(
            lambda: vehicle_state(first), lambda s: s["armed"] is False, FLIGHT_WALL_S
        )

    # its events came through Redis, for the SSE of every replica
    client = redis.Redis.from_url(services.redis_url())
    try:
        entries = client.xrange(Names(settings.redis_prefix).plan_stream(replan["id"]))
    finally:
        client.close()
    statuses = [json.loads(fields[b"event"])["status"] for _, fields in entries]
    assert statuses[0] == "running" and statuses[-1] == "feasible", statuses

    report = replan["report"]
    assert report["outcome"] == "rerouted", report
    assert report["replan_of"] == plan_id and report["vehicle"] == "uav"
    assert landed["armed"] is False
    scenario = parse_scenario(scenario_data())
    track = track_local(track_path, scenario)
    airborne = track[track[:, 2] > 584.5]
    assert min_clearance_m(airborne, [ahead], scenario.uav.diameter_m) > 0
    assert np.hypot(track[-1, 0] - GOAL_M[0], track[-1, 1] - GOAL_M[1]) < 5.0
