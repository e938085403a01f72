"""One transport shared by the mission client, the command client and the telemetry tracker."""

from __future__ import annotations

import threading

import pytest

from mission.items import Frame, MissionItem
from mission.link import TransportClosedError, memory_pair
from mission.link.messages import (
    GlobalPositionInt,
    Heartbeat,
    MavType,
    MissionCurrent,
    MissionItemReached,
)
from mission.link.results import RetryPolicy
from mission.link.router import MessageRouter
from mission.link.vehicle_link import VehicleLink
from mission.mock import MockAutopilot

FAST = RetryPolicy(timeout_s=0.3, item_timeout_s=0.05, retries=3)


def mission(n: int) -> list[MissionItem]:
    home = MissionItem.home(-35.0, 149.0, 500.0)
    takeoff = MissionItem.takeoff(-35.0, 149.0, 20.0, Frame.GLOBAL_RELATIVE_ALT)
    wps = [
        MissionItem.waypoint(-35.0 + i * 1e-4, 149.0, 20.0, Frame.GLOBAL_RELATIVE_ALT)
        for i in range(n - 2)
    ]
    return [item.with_seq(seq) for seq, item in enumerate([home, takeoff, *wps])]


def test_mission_upload_commands_and_telemetry_share_one_link() -> None:
    gcs_end, vehicle_end = memory_pair()
    with (
        MockAutopilot("memory", transport=vehicle_end, speedup=20) as autopilot,
        VehicleLink(gcs_end, policy=FAST) as link,
    ):
        link.wait_heartbeat(2.0)
        items = mission(6)
        errors: list[BaseException] = []

        def command_meanwhile() -> None:
            try:
                commander = link.commander()
                for _ in range(5):
                    commander.arm()
                commander.close()
            except Exception as exc:  # noqa: BLE001 - reported by the assert below
                errors.append(exc)

        thread = threading.Thread(target=command_meanwhile)
        thread.start()
        with link.mission_client() as client:
            assert client.autopilot is not None  # taken from the link, not waited for
            result = client.upload(items)
            back = client.download()
        thread.join(5.0)
        assert errors == []
        assert result.verified and result.skipped_seqs == (0,)
        assert back.items[1:] == items[1:]
        assert autopilot.mission() == items
        state = link.state()
        assert state.connected and state.armed is not None and state.position is not None
        assert state.mission.total == len(items)
        with link.mission_client() as client:  # the link outlives each client
            assert client.download().items[1:] == items[1:]


def test_router_sends_the_gcs_heartbeat_and_channels_get_only_their_kinds() -> None:
    gcs_end, vehicle_end = memory_pair()
    router = MessageRouter(gcs_end, periodic=Heartbeat(), period_s=0.05)
    positions = router.channel((GlobalPositionInt,))
    everything = router.channel()
    with router:
        heartbeat = vehicle_end.recv(1.0)
        assert isinstance(heartbeat, Heartbeat) and heartbeat.type == MavType.GCS
        vehicle_end.send(MissionCurrent(seq=1))
        vehicle_end.send(GlobalPositionInt(lat=7))
        got = positions.recv(1.0)
        assert isinstance(got, GlobalPositionInt) and got.lat == 7
        assert positions.recv(0.05) is None
        kinds = [type(everything.recv(1.0)) for _ in range(2)]
        assert kinds == [MissionCurrent, GlobalPositionInt]
        positions.close()
        with pytest.raises(TransportClosedError):
            positions.recv(0.01)
        vehicle_end.send(MissionItemReached(seq=3))  # the router goes on for the others
        assert isinstance(everything.recv(1.0), MissionItemReached)
    with pytest.raises(TransportClosedError):
        everything.recv(1.0)  # closing the router wakes and ends every channel


def test_an_unread_channel_keeps_only_the_newest_messages() -> None:
    gcs_end, vehicle_end = memory_pair()
    with MessageRouter(gcs_end) as router:
        idle = router.channel((MissionItemReached,), maxsize=3)
        probe = router.channel((MissionItemReached,))
        for seq in range(10):
            vehicle_end.send(MissionItemReached(seq=seq))
        for seq in range(10):  # wait until all were routed
            got = probe.recv(1.0)
            assert isinstance(got, MissionItemReached) and got.seq == seq
        kept = [idle.recv(0.01) for _ in range(3)]
        assert [m.seq for m in kept if isinstance(m, MissionItemReached)] == [7, 8, 9]
        assert idle.recv(0.01) is None
