"""The pymavlink adapter: every message survives a real UDP hop; connection strings are checked."""

from __future__ import annotations

import dataclasses
import socket
from collections.abc import Iterator

import pytest

from mission.items import Frame, MissionItem, deg_to_e7
from mission.link.compare import item_differences
from mission.link.errors import ConnectionFailedError
from mission.link.mavlink_adapter import MavlinkTransport, open_transport
from mission.link.messages import (
    Heartbeat,
    MavAutopilot,
    MavType,
    Message,
    MissionAck,
    MissionClearAll,
    MissionCount,
    MissionCurrent,
    MissionItemInt,
    MissionRequest,
    MissionRequestInt,
    MissionRequestList,
    MissionSetCurrent,
    MissionWritePartialList,
)
from mission.link.urls import parse_url
from mission.mock import MockAutopilot

TO_VEHICLE = {"target_system": 1, "target_component": 1}
ITEM = MissionItem(
    seq=3, frame=Frame.GLOBAL_RELATIVE_ALT, command=16, current=0, autocontinue=1,
    param1=1.5, param2=2.0, param3=-1.0, param4=float("nan"),
    x=deg_to_e7(-35.3632621), y=deg_to_e7(149.1652371), z=42.25, mission_type=2,
)  # fmt: skip

MESSAGES: list[Message] = [
    Heartbeat(type=MavType.QUADROTOR, autopilot=MavAutopilot.PX4, base_mode=1, custom_mode=7),
    MissionCount(count=301, mission_type=1, **TO_VEHICLE),
    MissionRequestList(mission_type=2, **TO_VEHICLE),
    MissionRequestInt(seq=299, mission_type=1, **TO_VEHICLE),
    MissionRequest(seq=7, **TO_VEHICLE),
    MissionItemInt(item=ITEM, **TO_VEHICLE),
    MissionAck(result=13, mission_type=1, **TO_VEHICLE),
    MissionClearAll(mission_type=255, **TO_VEHICLE),
    MissionSetCurrent(seq=4, **TO_VEHICLE),
    MissionCurrent(seq=4, total=9),
    MissionWritePartialList(start_index=2, end_index=5, **TO_VEHICLE),
]


@pytest.fixture
def udp_pair() -> Iterator[tuple[MavlinkTransport, MavlinkTransport]]:
    vehicle = open_transport("udpin:127.0.0.1:0", 1, 1)
    host, port = vehicle.local_address or ("", 0)
    gcs = open_transport(f"udpout:{host}:{port}", 255, 190)
    yield gcs, vehicle
    gcs.close()
    vehicle.close()


def same(sent: Message, got: Message) -> bool:
    """Equal apart from the sender ids the transport stamps (items: float32-aware, NaN-safe)."""
    stamped = dataclasses.replace(sent, src_system=got.src_system, src_component=got.src_component)
    if isinstance(sent, MissionItemInt) and isinstance(got, MissionItemInt):
        targets = (sent.target_system, sent.target_component, sent.legacy_float)
        same_targets = targets == (got.target_system, got.target_component, got.legacy_float)
        return same_targets and got.seq == sent.seq and item_differences(sent.item, got.item) == []
    return stamped == got


def test_every_message_round_trips_over_udp(
    udp_pair: tuple[MavlinkTransport, MavlinkTransport],
) -> None:
    gcs, vehicle = udp_pair
    for msg in MESSAGES:
        gcs.send(msg)
        got = vehicle.recv(2.0)
        assert got is not None, f"{type(msg).__name__} did not arrive"
        assert (got.src_system, got.src_component) == (255, 190)
        assert same(msg, got), f"{msg} != {got}"
    assert vehicle.recv(0.05) is None


def test_legacy_float_item_goes_as_mission_item_and_comes_back_rounded(
    udp_pair: tuple[MavlinkTransport, MavlinkTransport],
) -> None:
    gcs, vehicle = udp_pair
    gcs.send(MissionItemInt(item=ITEM, legacy_float=True, **TO_VEHICLE))
    got = vehicle.recv(2.0)
    assert isinstance(got, MissionItemInt) and got.legacy_float
    # float32 degrees: the reason MISSION_ITEM_INT is used everywhere else
    assert abs(got.item.x - ITEM.x) < 20 and abs(got.item.y - ITEM.y) < 100
    assert got.item.command == ITEM.command and got.item.z == ITEM.z


def test_recv_times_out_with_none(udp_pair: tuple[MavlinkTransport, MavlinkTransport]) -> None:
    _, vehicle = udp_pair
    assert vehicle.recv(0.1) is None


def test_tcpin_serves_one_client_after_another() -> None:
    from mission.link import connect

    items = [MissionItem.home(-35.0, 149.0, 100.0)]
    with MockAutopilot("tcpin:127.0.0.1:0") as autopilot:
        for _ in range(2):
            with connect(autopilot.connect_url, heartbeat_timeout_s=5.0) as client:
                assert client.upload(items).verified


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("udpin:0.0.0.0:14550", ("udpin:0.0.0.0:14550", None)),
        ("udpout:127.0.0.1:14550", ("udpout:127.0.0.1:14550", None)),
        ("tcp:localhost:5760", ("tcp:localhost:5760", None)),
        ("tcpin:127.0.0.1:0", ("tcpin:127.0.0.1:0", None)),
        ("udp:127.0.0.1:14550", ("udpin:127.0.0.1:14550", None)),  # pymavlink's udp: listens
        ("udp:0.0.0.0:0", ("udpin:0.0.0.0:0", None)),
        ("/dev/ttyUSB0,57600", ("/dev/ttyUSB0", 57600)),
        ("/dev/ttyACM0", ("/dev/ttyACM0", 57600)),
        ("COM3,115200", ("COM3", 115200)),
    ],
)
def test_connection_strings(url: str, expected: tuple[str, int | None]) -> None:
    assert parse_url(url) == expected


@pytest.mark.parametrize(
    "url",
    [
        "",
        "udpout:127.0.0.1",
        "udpout:127.0.0.1:0",
        "tcp:host:99999",
        "udpin::5",
        "udp:1.2.3.4",
        "udpin:::1:14550",  # IPv6: pymavlink cannot open it
        "udpout:127.0.0.1:65536",
        "udpout:127.0.0.1:-1",
        "tcp:127.0.0.1:0",
        "serial:ttyUSB0",
        "/dev/x,fast",
    ],
)
def test_bad_connection_strings_are_refused(url: str) -> None:
    with pytest.raises(ValueError, match="connection"):
        parse_url(url)


def test_udp_scheme_listens_like_udpin() -> None:
    vehicle = open_transport("udp:127.0.0.1:0", 1, 1)
    try:
        assert vehicle.local_address is not None
        host, port = vehicle.local_address
        gcs = open_transport(f"udpout:{host}:{port}", 255, 190)
        try:
            gcs.send(MESSAGES[0])
            assert isinstance(vehicle.recv(2.0), Heartbeat)
        finally:
            gcs.close()
    finally:
        vehicle.close()


def test_a_udp_port_has_one_listener() -> None:
    first = open_transport("udpin:127.0.0.1:0", 1, 1)
    try:
        _, port = first.local_address or ("", 0)
        with pytest.raises(ConnectionFailedError, match="already in use"):
            open_transport(f"udpin:127.0.0.1:{port}", 1, 1)
        with pytest.raises(ConnectionFailedError, match="already in use"):
            open_transport(f"udp:127.0.0.1:{port}", 1, 1)
    finally:
        first.close()


def test_a_port_shared_by_another_reuseaddr_program_is_refused() -> None:
    # What MAVProxy or another pymavlink program does: SO_REUSEADDR on its listening socket.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as other:
        other.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        other.bind(("127.0.0.1", 0))
        port = other.getsockname()[1]
        with pytest.raises(ConnectionFailedError, match="already in use"):
            open_transport(f"udpin:127.0.0.1:{port}", 1, 1)


def test_a_listener_closed_frees_its_port() -> None:
    first = open_transport("udpin:127.0.0.1:0", 1, 1)
    _, port = first.local_address or ("", 0)
    first.close()
    again = open_transport(f"udpin:127.0.0.1:{port}", 1, 1)
    assert again.local_address == ("127.0.0.1", port)
    again.close()
