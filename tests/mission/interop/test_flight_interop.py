"""MAVSDK (real third-party code) as the ground station of our flying mock, both profiles:
mission upload, geofence upload, arm, start, and telemetry / mission progress to the end."""

from __future__ import annotations

import math
import time
from typing import Any

import pytest

from mission.mock import MockAutopilot
from mission.mock.fence import fence_from_items
from mission.mock.kinematics import distance_m
from tests.mission.mock.flying import HOME, at, mission

pytestmark = pytest.mark.interop


def raw_items(module: Any, profile: str) -> list[Any]:
    items = mission(
        [(800, 0, 40), (800, 800, 50)], speed_m_s=20.0, home_item=profile == "ardupilot"
    )
    return [
        module.MissionItem(
            item.seq,
            item.frame,
            item.command,
            int(item.seq == 0),
            item.autocontinue,
            item.param1,
            item.param2,
            item.param3,
            item.param4,
            item.x,
            item.y,
            item.z,
            0,
        )
        for item in items
    ]


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_mavsdk_flies_a_mission_on_our_mock_and_follows_its_telemetry(profile: str) -> None:
    mavsdk = pytest.importorskip("mavsdk")
    telemetry_module = pytest.importorskip("mavsdk.plugins.telemetry")
    mission_raw = pytest.importorskip("mavsdk.plugins.mission_raw")
    geofence = pytest.importorskip("mavsdk.plugins.geofence")
    action = pytest.importorskip("mavsdk.plugins.action")
    items = raw_items(mission_raw, profile)
    fence_lat, fence_lon = at(-1500, -1500)  # away from the route
    with MockAutopilot("udpin:127.0.0.1:0", profile=profile, home=HOME, speedup=50) as autopilot:
        _, port = autopilot.address
        config = mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION
        )
        with mavsdk.Mavsdk(config) as instance:
            instance.add_any_connection(f"udpout://127.0.0.1:{port}")
            system = instance.first_autopilot(10.0)
            assert system is not None
            telemetry = telemetry_module.Telemetry(system)
            raw = mission_raw.MissionRaw(system)
            raw.upload_mission(items)
            circle = geofence.Circle(
                geofence.Point(fence_lat, fence_lon), 120.0, geofence.FenceType.EXCLUSION
            )
            geofence.Geofence(system).upload_geofence(geofence.GeofenceData([], [circle]))
            action.Action(system).arm()
            raw.start_mission()
            modes, positions, progress = set(), [], None
            deadline = time.monotonic() + 25.0
            while time.monotonic() < deadline:
                progress = raw.mission_progress()
                modes.add(int(telemetry.flight_mode()))
                position = telemetry.position()
                positions.append(
                    (position.latitude_deg, position.longitude_deg, position.relative_altitude_m)
                )
                if progress.total and progress.current == progress.total:
                    break
                time.sleep(0.1)
        stored_fence = fence_from_items(autopilot.mission(1))
        body = autopilot.vehicle.sim.body
    assert progress is not None and (progress.current, progress.total) == (len(items), len(items))
    assert int(telemetry_module.FlightMode.MISSION) in modes
    flown = [(lat, lon) for lat, lon, alt in positions if not math.isnan(alt) and alt > 1.0]
    assert flown and max(distance_m(lat, lon, *HOME[:2]) for lat, lon in flown) > 700
    assert distance_m(body.lat_deg, body.lon_deg, *HOME[:2]) < 2.5  # RTL: back home
    assert [(c.inclusion, c.radius_m) for c in stored_fence.circles] == [(False, 120.0)]
    circle_at = stored_fence.circles[0]
    assert distance_m(circle_at.lat_deg, circle_at.lon_deg, fence_lat, fence_lon) < 0.05
