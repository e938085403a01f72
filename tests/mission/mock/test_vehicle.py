"""The mock vehicle without I/O: commands and refusals per autopilot, the fence, wall-clock
telemetry rates at any speed-up, and a mission replaced in flight through the real server."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import pytest

from mission.items import Frame, MissionItem, MissionType, deg_to_e7
from mission.link.messages import (
    CommandAck,
    CommandLong,
    FenceStatus,
    GlobalPositionInt,
    MavResult,
    Message,
    MissionCount,
    MissionCurrent,
    MissionItemInt,
    MissionItemReached,
    MissionSetCurrent,
    MissionState,
    SysStatus,
)
from mission.link.modes import px4_custom_mode
from mission.mock.kinematics import distance_m
from mission.mock.profiles import profile_named
from mission.mock.server import MissionServer
from mission.mock.track import TrackSample
from mission.mock.vehicle import MockVehicle
from tests.mission.mock.flying import HOME, at, mission

GCS = {"src_system": 255, "src_component": 190, "target_system": 1, "target_component": 1}


class Rig:
    """A server and a vehicle wired as the autopilot loop wires them, on a virtual wall clock."""

    def __init__(self, profile: str, speedup: float = 50.0) -> None:
        self.now = 0.0
        self.server = MissionServer(
            profile_named(profile), MissionItem.home(*HOME), on_stored=self._stored
        )
        self.samples: list[TrackSample] = []
        self.vehicle = MockVehicle(
            profile,
            profile_named(profile).autopilot,
            self.server,
            HOME,
            self.now,
            speedup=speedup,
            on_sample=self.samples.append,
        )
        self.out: list[Message] = []

    def _stored(self, mission_type: int, items: list[MissionItem]) -> None:
        self.vehicle.mission_stored(mission_type, items)

    def send(self, msg: Message) -> list[Message]:
        replies = self.server.handle(msg, self.now) + self.vehicle.handle(msg, self.now)
        self.out += replies
        return replies

    def command(self, command: int, *params: float) -> int:
        p = [*params, *[0.0] * (7 - len(params))]
        replies = self.send(
            CommandLong(command=command, param1=p[0], param2=p[1], param3=p[2], **GCS)
        )
        acks = [r for r in replies if isinstance(r, CommandAck)]
        assert len(acks) == 1 and acks[0].command == command
        return acks[0].result

    def upload(self, items: Sequence[MissionItem], mission_type: int = MissionType.MISSION) -> None:
        self.send(MissionCount(count=len(items), mission_type=mission_type, **GCS))
        for seq, item in enumerate(items):
            wire = dataclasses.replace(item, seq=seq, mission_type=mission_type)
            self.send(MissionItemInt(item=wire, **GCS))

    def run(self, wall_s: float, step_s: float | None = None, until: object = None) -> None:
        """Tick for `wall_s` (by default one 0.1 s flight step per tick), or `until()`."""
        step_s = step_s or 0.1 / self.vehicle.speedup
        end = self.now + wall_s
        while self.now < end - 1e-9:
            self.now += step_s
            self.out += self.vehicle.tick(self.now)
            if callable(until) and until():
                return

    def sent(self, kind: type[Message]) -> list[Message]:
        return [m for m in self.out if isinstance(m, kind)]

    @property
    def landed_and_disarmed(self) -> bool:
        return self.vehicle.sim.landed and not self.vehicle.armed


def flying_rig(profile: str, points: list[tuple[float, float, float]], end: str = "rtl") -> Rig:
    rig = Rig(profile)
    rig.upload(mission(points, end=end, home_item=profile == "ardupilot"))
    assert rig.command(400, 1.0) == MavResult.ACCEPTED
    assert rig.command(300) == MavResult.ACCEPTED
    rig.run(5.0, until=lambda: rig.vehicle.sim.current_seq >= (2 if profile == "ardupilot" else 1))
    return rig


@pytest.mark.parametrize(
    ("profile", "code"), [("ardupilot", MavResult.FAILED), ("px4", MavResult.DENIED)]
)
def test_disarm_in_flight_is_refused_on_the_ground_accepted(profile: str, code: int) -> None:
    rig = flying_rig(profile, [(1000, 0, 30)])
    assert not rig.vehicle.sim.landed
    assert rig.command(400, 0.0) == code
    assert rig.vehicle.armed
    assert rig.command(400, 0.0, 21196.0) == MavResult.ACCEPTED  # forced
    ground = Rig(profile)
    assert ground.command(400, 1.0) == MavResult.ACCEPTED
    assert ground.command(400, 0.0) == MavResult.ACCEPTED


def test_ardupilot_refuses_auto_from_the_ground_without_a_takeoff_item_px4_does_not() -> None:
    no_takeoff = [MissionItem.home(*HOME), MissionItem.waypoint(*at(100, 0), 30, 6)]
    rig = Rig("ardupilot")
    rig.upload(no_takeoff)
    assert rig.command(176, 1.0, 3.0) == MavResult.FAILED  # AUTO
    assert rig.command(300) == MavResult.FAILED
    assert rig.vehicle.mode == "STABILIZE"
    rig.upload(mission([(100, 0, 30)]))
    assert rig.command(176, 1.0, 3.0) == MavResult.ACCEPTED and rig.vehicle.mode == "AUTO"
    px4 = Rig("px4")
    px4.upload(no_takeoff[1:])
    assert px4.command(176, 1.0, 4.0, 4.0) == MavResult.ACCEPTED and px4.vehicle.mode == "MISSION"


@pytest.mark.parametrize(
    ("profile", "code"), [("ardupilot", MavResult.FAILED), ("px4", MavResult.DENIED)]
)
def test_start_without_a_mission_is_refused(profile: str, code: int) -> None:
    rig = Rig(profile)
    assert rig.command(400, 1.0) == MavResult.ACCEPTED
    assert rig.command(300) == code
    assert rig.command(224, 3.0) == code  # no item 3 either
    assert rig.command(31000) == MavResult.UNSUPPORTED


def test_heartbeat_carries_arming_and_the_profiles_mode_numbers() -> None:
    rig = flying_rig("px4", [(1000, 0, 30)])
    heartbeat = rig.vehicle.heartbeat()
    assert heartbeat.base_mode & 128 and heartbeat.custom_mode == px4_custom_mode(4, 4)
    assert rig.command(20) == MavResult.ACCEPTED
    assert rig.vehicle.heartbeat().custom_mode == px4_custom_mode(4, 5)
    copter = flying_rig("ardupilot", [(1000, 0, 30)])
    assert copter.vehicle.heartbeat().custom_mode == 3
    assert copter.command(176, 1.0, 17.0) == MavResult.ACCEPTED  # BRAKE
    assert copter.vehicle.heartbeat().custom_mode == 17


def test_telemetry_rates_are_wall_clock_rates_whatever_the_speedup() -> None:
    for speedup in (1.0, 50.0):
        rig = flying_rig("ardupilot", [(5000, 0, 30)])
        rig.vehicle.speedup = speedup
        rig.out.clear()
        rig.run(10.0, step_s=0.01)
        assert 99 <= len(rig.sent(GlobalPositionInt)) <= 101  # 10 Hz
        assert 9 <= len(rig.sent(SysStatus)) <= 11  # 1 Hz
        assert 9 <= len(rig.sent(FenceStatus)) <= 11


def test_mission_current_and_reached_follow_the_flight_and_battery_drains() -> None:
    rig = flying_rig("ardupilot", [(300, 0, 30), (300, 300, 30)])
    rig.run(60.0, until=lambda: rig.landed_and_disarmed)
    assert rig.landed_and_disarmed
    reached = [m.seq for m in rig.sent(MissionItemReached) if isinstance(m, MissionItemReached)]
    assert reached == [1, 2, 3, 4]  # take-off, two waypoints, RTL
    currents = [m for m in rig.sent(MissionCurrent) if isinstance(m, MissionCurrent)]
    seqs = [m.seq for m in currents]
    assert seqs == sorted(seqs) and {1, 2, 3, 4} <= set(seqs)
    assert currents[-1].mission_state == MissionState.COMPLETE
    assert rig.vehicle.battery_pct < 100.0
    assert [s.current_seq for s in rig.samples] == sorted(s.current_seq for s in rig.samples)


def test_legacy_mission_set_current_moves_the_flown_index() -> None:
    rig = flying_rig("ardupilot", [(1000, 0, 30), (1000, 1000, 30), (0, 1000, 30)])
    rig.send(MissionSetCurrent(seq=4, **GCS))
    rig.run(0.1)
    assert rig.vehicle.sim.current_seq == 4
    rig.run(30.0, until=lambda: rig.vehicle.sim.current_seq == 5)
    reached = [m.seq for m in rig.sent(MissionItemReached) if isinstance(m, MissionItemReached)]
    assert reached == [1, 4]  # take-off, then straight to item 4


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


@pytest.mark.parametrize(("profile", "mode"), [("ardupilot", "RTL"), ("px4", "LOITER")])
def test_a_fence_breach_is_reported_and_answered_with_the_profiles_action(
    profile: str, mode: str
) -> None:
    rig = Rig(profile)
    rig.upload([exclusion_circle(1000, 0, 100)], MissionType.FENCE)
    rig.upload(mission([(2000, 0, 30)], home_item=profile == "ardupilot"))
    rig.command(400, 1.0)
    rig.command(300)
    rig.run(20.0, until=lambda: rig.vehicle.breach_count > 0)
    assert rig.vehicle.mode == mode
    breach = rig.vehicle.breaches[0]
    assert 900 <= distance_m(breach[1], breach[2], *HOME[:2]) <= 901.3  # one step inside
    statuses = [m for m in rig.sent(FenceStatus) if isinstance(m, FenceStatus)]
    breach_reports = [m for m in statuses if m.breach_status == 1]
    assert breach_reports and breach_reports[0].breach_count == 1
    assert breach_reports[0].breach_type == 3  # boundary
    rig.run(60.0, until=lambda: rig.landed_and_disarmed)
    body = rig.vehicle.sim.body
    if profile == "ardupilot":
        assert rig.landed_and_disarmed
        assert distance_m(body.lat_deg, body.lon_deg, *HOME[:2]) < 0.01
    else:
        assert not rig.vehicle.sim.landed
        assert distance_m(body.lat_deg, body.lon_deg, breach[1], breach[2]) < 0.01  # holds


def test_px4_swaps_a_mission_uploaded_in_flight_and_takes_its_flagged_item() -> None:
    rig = flying_rig("px4", [(1000, 0, 30), (1000, 1000, 30)])
    new = mission([(0, -800, 30), (500, -800, 30), (500, 0, 30)], home_item=False)
    new = [dataclasses.replace(item, current=int(seq == 2)) for seq, item in enumerate(new)]
    rig.send(MissionCount(count=len(new), **GCS))
    rig.send(MissionItemInt(item=new[0], **GCS))
    rig.run(1.0)
    assert rig.vehicle.sim.current_seq == 1  # the old mission flies on during the upload
    for item in new[1:]:
        rig.send(MissionItemInt(item=item, **GCS))
    assert rig.vehicle.sim.current_seq == 2 and rig.server.current_seq == 2
    rig.run(60.0, until=lambda: rig.vehicle.sim.current_seq == 3)
    body = rig.vehicle.sim.body
    assert distance_m(body.lat_deg, body.lon_deg, *at(500, -800)) < 2.5


def test_ardupilot_keeps_its_index_and_flies_items_as_they_arrive() -> None:
    rig = flying_rig("ardupilot", [(1000, 0, 30), (1000, 1000, 30)])
    assert rig.vehicle.sim.current_seq == 2
    new = mission([(-1000, 0, 30), (-1000, -1000, 30)])
    rig.send(MissionCount(count=len(new), **GCS))
    for item in new[:3]:  # items 0..2 arrive; item 2 is the one being flown
        rig.send(MissionItemInt(item=item, **GCS))
    assert rig.vehicle.sim.current_seq == 2
    rig.run(60.0, until=lambda: rig.vehicle.sim.current_seq == 3)
    body = rig.vehicle.sim.body
    assert distance_m(body.lat_deg, body.lon_deg, *at(-1000, 0)) < 2.5  # the new item 2


def test_nan_params_are_answered_never_crash_the_vehicle() -> None:
    nan = float("nan")
    rig = Rig("px4")
    rig.upload(mission([(300, 0, 30)], home_item=False))
    assert rig.command(400, 1.0, nan) == MavResult.ACCEPTED  # MAVSDK sends NaN for "unused"
    assert rig.command(176, 1.0, nan, nan) == MavResult.TEMPORARILY_REJECTED  # no such mode
    assert rig.command(224, nan) == MavResult.DENIED
    assert rig.command(300, nan, nan) == MavResult.ACCEPTED
    rig.run(60.0, until=lambda: rig.landed_and_disarmed)
    assert rig.landed_and_disarmed


def test_items_with_nan_params_and_altitude_are_flown() -> None:
    items = mission([(300, 0, 30), (300, 300, 30)])
    items[2] = dataclasses.replace(items[2], param1=float("nan"), param2=float("nan"))
    items[3] = dataclasses.replace(items[3], z=float("nan"))  # keeps the altitude it has
    rig = Rig("ardupilot")
    rig.upload(items)
    rig.command(400, 1.0)
    rig.command(300)
    rig.run(60.0, until=lambda: rig.landed_and_disarmed)
    assert rig.landed_and_disarmed
    assert max(s.alt_amsl_m for s in rig.samples) <= HOME[2] + 30 + 1e-3
