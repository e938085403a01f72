"""Vehicle operations through the whole service: a real uvicorn server whose live link reaches a
flying mock autopilot over loopback UDP, on both profiles, at speed-up 50.

A plan is uploaded with `POST /v1/plans/{id}/uploads` (over the live link), armed and started
with the commands route, held and resumed; the state the service reports (`GET
/v1/vehicles/{name}` and the event stream) follows the flight, the track route returns the
flown positions, and the mission ends as its end item says. Before the vehicle is switched on,
a command finds it silent (504); in flight a disarm is refused (409 naming the MAV_RESULT).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from gcs_planner.api.main import create_app
from gcs_planner.core.config import VehicleConfig
from gcs_planner.planning.fence import Fence, FenceCircle, check_path_in_fence
from gcs_planner.planning.geometry import point_segment_distance
from mission.formats.waypoints import read_waypoints
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.compare import mission_differences
from mission.mock import MockAutopilot
from mission.mock.kinematics import distance_m, offset_m
from mission.profiles import get_profile
from tests.e2e.support import ServerThread, poll, vehicle_state, wait_ready
from tests.gcs_planner.api.support import free_udp_port, make_settings, plan_body, scenario
from tests.gcs_planner.vehicles.support import EventRecorder, unannounced_changes, wait_for
from tests.mission.mock.flying import segment_distance_m

pytestmark = pytest.mark.e2e
SPEEDUP = 50.0
FLIGHT_WALL_S = 30.0
NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF = 16, 21, 22
MAV_CMD_NAV_LAST = 95  # MAV_CMD_NAV_* are below it, MAV_CMD_DO_* above
MISSION_MODE = {"ardupilot": "AUTO", "px4": "MISSION"}
HOLD_MODES = {"ardupilot": {"BRAKE", "LOITER"}, "px4": {"LOITER"}}
REFUSALS = {"FAILED", "DENIED", "TEMPORARILY_REJECTED"}


def command(client: httpx.Client, name: str, **extra: Any) -> httpx.Response:
    return client.post("/v1/vehicles/uav/commands", json={"command": name, **extra})


def route_of(items: list[MissionItem], end: str) -> list[tuple[float, float]]:
    """The horizontal route flown: home, every waypoint, then home again (RTL) or the LAND point."""
    home = (items[0].lat_deg, items[0].lon_deg)
    route = [home, *[(i.lat_deg, i.lon_deg) for i in items if i.command == NAV_WAYPOINT][1:]]
    if end == "rtl":
        route.append(home)
    else:
        land = next(i for i in items if i.command == NAV_LAND)
        route.append((land.lat_deg, land.lon_deg))
    return route


def off_route_m(points: list[tuple[float, float]], route: list[tuple[float, float]]) -> float:
    origin = route[0]
    legs = list(itertools.pairwise([offset_m(*origin, *p) for p in route]))
    return max(
        min(segment_distance_m(offset_m(*origin, *p), a, b) for a, b in legs) for p in points
    )


@pytest.fixture(params=[("ardupilot", "rtl"), ("px4", "land")], ids=["ardupilot", "px4"])
def setup(
    request: pytest.FixtureRequest, tmp_path: Path
) -> Iterator[tuple[httpx.Client, str, str, int]]:
    profile, end = request.param
    port = free_udp_port()  # the vehicle is switched on later, on this port
    settings = make_settings(
        tmp_path,
        upload_timeout_s=2.0,
        command_timeout_s=0.3,
        command_retries=2,
        vehicles=[VehicleConfig(name="uav", url=f"udpout:127.0.0.1:{port}", profile=profile)],
    )
    with (
        ServerThread(create_app(settings)) as server,
        httpx.Client(base_url=server.base_url, timeout=30.0) as client,
    ):
        wait_ready(client)
        yield client, profile, end, port


def test_a_plan_is_uploaded_flown_and_followed_through_the_service(
    setup: tuple[httpx.Client, str, str, int], tmp_path: Path
) -> None:
    client, profile, end, port = setup
    mission = {"autopilot": profile, "alt_frame": "relative", "speed_m_s": 12, "end": end}
    request_body = plan_body(scenario=scenario(threats=1), mission=mission)
    response = client.post("/v1/plans", json=request_body)
    assert response.status_code == 202, response.text
    plan_id = response.json()["id"]
    plan = poll(client, f"/v1/plans/{plan_id}", {"feasible", "infeasible", "failed"})
    assert plan["status"] == "feasible", plan
    items = read_waypoints(client.get(f"/v1/plans/{plan_id}/mission.waypoints").text)
    home = items[0]
    onboard = get_profile(profile).wire_items(items)  # PX4 gets no home row: it would fly it

    # Nothing answers yet: the link is open, the vehicle silent.
    detail = client.get("/v1/vehicles/uav").json()
    assert detail["link"]["open"] is True and detail["state"]["connected"] is False
    assert "url" not in detail and str(port) not in str(detail)
    silent = command(client, "arm")
    assert silent.status_code == 504, silent.text
    assert "no heartbeat from vehicle 'uav'" in silent.json()["detail"]

    with MockAutopilot(
        f"udpin:127.0.0.1:{port}",
        profile=profile,
        home=(home.lat_deg, home.lon_deg, home.z),
        speedup=SPEEDUP,
    ) as autopilot:
        wait_for(lambda: vehicle_state(client), lambda s: s["connected"])
        response = client.post(f"/v1/plans/{plan_id}/uploads", json={"vehicle": "uav"})
        assert response.status_code == 202, response.text
        upload = poll(client, f"/v1/uploads/{response.json()['id']}", {"verified", "failed"})
        assert upload["status"] == "verified", upload
        assert mission_differences(onboard, autopilot.mission()) == []
        assert upload["readback"]["items_sent"] == len(onboard)
        assert autopilot.mission()[profile == "ardupilot"].command == NAV_TAKEOFF
        assert client.get("/v1/vehicles/uav").json()["link"]["opens"] == 1  # the same link

        with EventRecorder(str(client.base_url), "/v1/vehicles/uav/events") as recorder:
            samples = fly(client, autopilot, profile)
        final = samples[-1]
        body = autopilot.vehicle.sim.body
        track = client.get("/v1/vehicles/uav/track").json()

    # It ended as its end item says: back home (RTL) or at the LAND point, on the ground.
    route = route_of(items, end)
    assert final["armed"] is False and final["mission"]["state"] == "complete"
    position = final["position"]
    assert abs(position["alt_rel_m"]) < 0.05
    assert distance_m(position["lat_deg"], position["lon_deg"], *route[-1]) < 2.5
    assert distance_m(position["lat_deg"], position["lon_deg"], body.lat_deg, body.lon_deg) < 0.5

    # GET followed the flight: every item current in turn, the mission mode, the route.
    seqs = [s["mission"]["current_seq"] for s in samples if s["mission"]["current_seq"]]
    assert seqs == sorted(seqs) and seqs[-1] == len(onboard) - 1
    assert MISSION_MODE[profile] in {s["mode"] for s in samples}
    flown = [
        (s["position"]["lat_deg"], s["position"]["lon_deg"])
        for s in samples
        if s["position"] is not None and s["position"]["alt_rel_m"] > 1.0
    ]
    assert len(flown) > 10 and off_route_m(flown, route) < 3.0

    # The event stream: every watched change announced, in order, all of the flight's.
    assert recorder.error is None, recorder.error
    events = recorder.events
    assert unannounced_changes(events) == []
    changes = [data for name, data in events if name == "change"]
    assert [c["armed"] for c in changes if "armed" in c["changed"]][-2:] == [True, False]
    modes = [c["mode"] for c in changes if "mode" in c["changed"]]
    assert MISSION_MODE[profile] in modes and HOLD_MODES[profile] & set(modes)
    streamed = {c["mission"]["current_seq"] for c in changes}
    navigation = {item.seq for item in onboard[1:] if item.command < MAV_CMD_NAV_LAST}
    assert navigation <= streamed  # DO_ items run at once: the vehicle may skip reporting them
    assert sum(name == "state" for name, _ in events) >= 3

    # The track route: the flown positions, oldest first, along the route.
    points = track["points"]
    times = [p["t_s"] for p in points]
    assert times == sorted(times) and len(points) > 20
    airborne = [(p["lat_deg"], p["lon_deg"]) for p in points if p["alt_rel_m"] > 1.0]
    assert len(airborne) > 10 and off_route_m(airborne, route) < 3.0
    assert_inside_fence_and_clear(plan["report"], request_body["scenario"], airborne)
    cut_s = times[len(times) // 2]
    later = client.get("/v1/vehicles/uav/track", params={"since_s": cut_s}).json()
    later_times = [p["t_s"] for p in later["points"]]
    expected = [t for t in times if t > cut_s]  # and what arrived after the first answer
    assert expected and later_times[: len(expected)] == expected
    assert all(t > cut_s for t in later_times)


def assert_inside_fence_and_clear(
    report: dict[str, Any], scenario_data: dict[str, Any], points_deg: list[tuple[float, float]]
) -> None:
    """The flown track, as a polyline in the scenario's local frame, stays inside the plan's own
    fence (exactly, leg by leg) and outside every threat's collision zone."""
    origin = scenario_data["origin"]
    frame = LocalFrame(origin["lat_deg"], origin["lon_deg"])
    x_m, y_m = frame.to_local([p[0] for p in points_deg], [p[1] for p in points_deg])
    track = np.column_stack([x_m, y_m])
    fence = report["fence"]
    circles = [
        FenceCircle(c["threat"], c["x_m"], c["y_m"], c["radius_m"]) for c in fence["circles"]
    ]
    assert len(circles) == len(scenario_data["threats"])  # unbounded threats: all fenced
    check = check_path_in_fence(track, Fence(np.array(fence["polygons"][0]["vertices_m"]), circles))
    assert check.inside, check.reasons
    diameter_m = scenario_data["uav"]["diameter_m"]
    for threat in scenario_data["threats"]:
        gap_m = point_segment_distance(
            track[:-1, 0], track[:-1, 1], track[1:, 0], track[1:, 1],
            np.array(threat["x_m"]), np.array(threat["y_m"]),
        ).min()  # fmt: skip
        assert gap_m >= threat["radius_m"] + diameter_m, (threat, gap_m)


def fly(client: httpx.Client, autopilot: MockAutopilot, profile: str) -> list[dict[str, Any]]:
    """Arm, start, hold on the first leg (refuse a disarm there), resume, and sample the state
    every 20 ms until the vehicle has landed with the mission complete; the samples."""
    for name in ("arm", "start"):
        response = command(client, name)
        assert response.status_code == 200, response.text
        assert response.json()["result"] == "ACCEPTED"
    samples: list[dict[str, Any]] = []

    def sample() -> dict[str, Any]:
        samples.append(vehicle_state(client))
        return samples[-1]

    def on_a_leg(state: dict[str, Any]) -> bool:
        seq = state["mission"]["current_seq"] or 0
        return seq >= 3 and (state["position"] or {}).get("alt_rel_m", 0) > 10

    wait_for(sample, on_a_leg, FLIGHT_WALL_S)
    held = command(client, "hold")
    assert held.status_code == 200, held.text
    still = wait_for(sample, lambda s: s["mode"] in HOLD_MODES[profile] and speed(s) < 0.01)
    # Stopped: the next position report is where the vehicle is (within one update).
    body = autopilot.vehicle.sim.body
    here = still["position"]
    assert distance_m(here["lat_deg"], here["lon_deg"], body.lat_deg, body.lon_deg) < 0.5
    assert abs(here["alt_amsl_m"] - body.alt_amsl_m) < 0.05

    refused = command(client, "disarm")
    assert refused.status_code == 409, refused.text
    assert refused.json()["result"] in REFUSALS
    assert refused.json()["result"] in refused.json()["detail"]
    resumed = command(client, "resume")
    assert resumed.status_code == 200 and resumed.json()["result"] == "ACCEPTED"

    def landed(state: dict[str, Any]) -> bool:
        return state["armed"] is False and state["mission"]["state"] == "complete"

    wait_for(sample, landed, FLIGHT_WALL_S)
    return samples


def speed(state: dict[str, Any]) -> float:
    velocity = state["velocity_m_s"]
    return math.inf if velocity is None else math.hypot(*velocity.values())
