"""A mission flown end to end over real loopback UDP against the flying mock, both profiles:
upload, arm and start through the link, follow the telemetry; the flown track (CSV) follows
the legs and ends as the end item says, and a fence circle on the route is breached and
answered (ArduPilot returns, PX4 holds). Simulated time runs 100 times faster."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from mission.items import Frame, MissionItem, MissionType, deg_to_e7
from mission.link.telemetry import VehicleState
from mission.link.vehicle_link import VehicleLink, open_vehicle_link
from mission.mock import MockAutopilot
from mission.mock.kinematics import distance_m
from mission.mock.track import read_track
from tests.mission.mock.flying import HOME, at, mission, off_route_m

SPEEDUP = 100.0
MISSION_MODE = {"ardupilot": "AUTO", "px4": "MISSION"}
LEGS = [(2000, 0, 60), (2000, 2000, 80), (0, 2000, 60)]  # ~8 km with the way home


def vehicle(profile: str, track: Path) -> MockAutopilot:
    return MockAutopilot(
        "udpin:127.0.0.1:0", profile=profile, home=HOME, speedup=SPEEDUP, track_path=track
    )


def follow(link: VehicleLink, done: object, timeout_s: float = 25.0) -> list[VehicleState]:
    """Sample the tracked state every 50 ms until `done(state)`; the samples."""
    samples = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        samples.append(link.state())
        if callable(done) and done(samples[-1]):
            return samples
        time.sleep(0.05)
    raise AssertionError(f"not done within {timeout_s} s: {samples[-1]}")


def on_ground(state: VehicleState) -> bool:
    landed = state.position is not None and abs(state.position.alt_rel_m) < 0.01
    return state.armed is False and landed


def landed_and_finished(state: VehicleState) -> bool:
    return state.armed is False and state.mission.state == "complete"


@pytest.mark.parametrize(("profile", "end"), [("ardupilot", "rtl"), ("px4", "land")])
def test_a_mission_is_flown_end_to_end_and_the_tracker_follows_it(
    profile: str, end: str, tmp_path: Path
) -> None:
    track_path = tmp_path / "track.csv"
    items = mission(LEGS, end=end, speed_m_s=20.0, home_item=profile == "ardupilot")
    with (
        vehicle(profile, track_path) as autopilot,
        open_vehicle_link(autopilot.connect_url) as link,
    ):
        with link.mission_client() as client:
            assert client.upload(items).verified
        commander = link.commander()
        assert commander.arm().result_name == "ACCEPTED"
        assert commander.start().result_name == "ACCEPTED"
        states = follow(link, landed_and_finished)
        commander.close()
    route = [HOME[:2], *[at(n, e) for n, e, _ in LEGS]]
    if end == "rtl":
        route.append(HOME[:2])
    samples = read_track(track_path)
    flown = [s for s in samples if s.alt_amsl_m > HOME[2] + 0.5]
    assert off_route_m([(s.lat_deg, s.lon_deg) for s in flown], route) < 2.5
    assert max(s.alt_amsl_m for s in samples) <= HOME[2] + 80 + 1e-3
    last = samples[-1]
    assert abs(last.alt_amsl_m - HOME[2]) < 0.01  # on the ground
    assert distance_m(last.lat_deg, last.lon_deg, *route[-1]) < 2.5  # home, or the LAND point
    assert last.current_seq == len(items) - 1
    # the tracker saw the same flight: every item current in turn, the mission mode, the route
    seqs = [s.mission.current_seq for s in states if s.mission.current_seq is not None]
    assert seqs == sorted(seqs) and set(range(len(items) - 4, len(items))) <= set(seqs)
    assert MISSION_MODE[profile] in {s.mode for s in states}
    positions = [
        (s.position.lat_deg, s.position.lon_deg)
        for s in states
        if s.position is not None and s.position.alt_rel_m > 0.5
    ]
    assert len(positions) > 20
    assert off_route_m(positions, route) < 2.5
    final = states[-1]
    assert final.connected and final.position is not None
    assert abs(final.position.alt_rel_m) < 0.01
    assert final.battery.remaining_pct is not None and final.battery.remaining_pct < 100


def exclusion_circle(north_m: float, east_m: float, radius_m: float) -> MissionItem:
    lat, lon = at(north_m, east_m)
    return MissionItem(
        seq=0,
        frame=Frame.GLOBAL_INT,
        command=5004,
        param1=radius_m,
        x=deg_to_e7(lat),
        y=deg_to_e7(lon),
    )


@pytest.mark.parametrize(("profile", "action_mode"), [("ardupilot", "RTL"), ("px4", "LOITER")])
def test_a_fence_circle_on_the_route_is_breached_reported_and_answered(
    profile: str, action_mode: str, tmp_path: Path
) -> None:
    track_path = tmp_path / "track.csv"
    items = mission([(1500, 0, 40)], speed_m_s=20.0, home_item=profile == "ardupilot")
    with (
        vehicle(profile, track_path) as autopilot,
        open_vehicle_link(autopilot.connect_url) as link,
    ):
        with link.mission_client() as client:
            client.upload([exclusion_circle(800, 0, 150)], mission_type=MissionType.FENCE)
            client.upload(items)
        assert len(autopilot.mission(MissionType.FENCE)) == 1
        commander = link.commander()
        commander.arm()
        commander.start()
        breach = follow(link, lambda s: s.fence.breach_count >= 1)[-1]
        states = follow(
            link, lambda s: s.mode == action_mode and (profile == "px4" or on_ground(s))
        )
        commander.close()
        breaches = list(autopilot.vehicle.breaches)
    assert breach.fence.breach_count == 1
    _t_s, lat, lon = breaches[0]
    assert 650 - 2.5 < distance_m(lat, lon, *HOME[:2]) <= 650 + 2.5  # where it entered
    samples = read_track(track_path)
    farthest = max(distance_m(s.lat_deg, s.lon_deg, *HOME[:2]) for s in samples)
    assert farthest < 650 + 2 * 20.0 * 0.1 + 2.5  # it never got deep into the circle
    final = states[-1]
    assert final.position is not None
    here = (final.position.lat_deg, final.position.lon_deg)
    if profile == "ardupilot":  # FENCE_ACTION 1: back home and landed
        assert distance_m(*here, *HOME[:2]) < 2.5 and abs(final.position.alt_rel_m) < 0.01
    else:  # GF_ACTION 2: holds where it breached
        time.sleep(0.3)
        still = autopilot.vehicle.sim.body
        assert distance_m(still.lat_deg, still.lon_deg, lat, lon) < 2.5
        assert final.position.alt_rel_m > 30
