"""Telemetry and command messages survive a real UDP hop through the pymavlink adapter."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.link.mavlink_adapter import MavlinkTransport, open_transport
from mission.link.messages import (
    CommandAck,
    CommandLong,
    FenceStatus,
    GlobalPositionInt,
    Message,
    MissionCurrent,
    MissionItemReached,
    SysStatus,
)

TO_VEHICLE = {"target_system": 1, "target_component": 1}
MESSAGES: list[Message] = [
    GlobalPositionInt(
        time_boot_ms=123_456,
        lat=-353_632_620,
        lon=1_491_652_370,
        alt=584_090,
        relative_alt=40_000,
        vx=-1200,
        vy=350,
        vz=-100,
        hdg=27_000,
    ),
    MissionCurrent(seq=4, total=9, mission_state=3, mission_mode=1),
    MissionItemReached(seq=7),
    SysStatus(voltage_battery=15_800, battery_remaining=72),
    FenceStatus(breach_status=1, breach_count=2, breach_type=3, breach_time=99_000),
    CommandLong(command=176, confirmation=2, param1=1.0, param2=4.0, param3=4.0, **TO_VEHICLE),
    CommandAck(command=400, result=5, progress=40, target_system=255, target_component=190),
]


@pytest.fixture(scope="module")
def udp_pair() -> Iterator[tuple[MavlinkTransport, MavlinkTransport]]:
    vehicle = open_transport("udpin:127.0.0.1:0", 1, 1)
    host, port = vehicle.local_address or ("", 0)
    gcs = open_transport(f"udpout:{host}:{port}", 255, 190)
    yield gcs, vehicle
    gcs.close()
    vehicle.close()


def hop(pair: tuple[MavlinkTransport, MavlinkTransport], msg: Message) -> Message:
    gcs, vehicle = pair
    gcs.send(msg)
    got = vehicle.recv(2.0)
    assert got is not None, f"{msg} was not delivered"
    return got


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: type(m).__name__)
def test_message_round_trips_over_udp(
    udp_pair: tuple[MavlinkTransport, MavlinkTransport], msg: Message
) -> None:
    got = hop(udp_pair, msg)
    assert got == dataclasses.replace(msg, src_system=255, src_component=190)


@settings(max_examples=25, deadline=None)
@given(
    lat=st.integers(-900_000_000, 900_000_000),
    lon=st.integers(-1_800_000_000, 1_800_000_000),
    alt=st.integers(-(2**31), 2**31 - 1),
    speeds=st.tuples(*[st.integers(-(2**15), 2**15 - 1)] * 3),
    hdg=st.integers(0, 65535),
)
def test_any_position_report_round_trips(
    udp_pair: tuple[MavlinkTransport, MavlinkTransport],
    lat: int,
    lon: int,
    alt: int,
    speeds: tuple[int, int, int],
    hdg: int,
) -> None:
    vx, vy, vz = speeds
    msg = GlobalPositionInt(
        lat=lat, lon=lon, alt=alt, relative_alt=-alt - 1, vx=vx, vy=vy, vz=vz, hdg=hdg
    )
    assert hop(udp_pair, msg) == dataclasses.replace(msg, src_system=255, src_component=190)
