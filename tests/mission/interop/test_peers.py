"""Interop with real third-party MAVLink peers: MAVSDK's MissionRawServer and MAVProxy."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from mission.formats import load_mission_file, write_waypoints
from mission.items import Frame, MissionItem
from mission.link import connect
from mission.link.compare import item_differences
from mission.mock import MockAutopilot

pytestmark = pytest.mark.interop

MISSIONS = Path(__file__).resolve().parents[3] / ".." / "shared" / "testdata" / "ardupilot-missions"
MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def sample_mission() -> list[MissionItem]:
    path = MISSIONS / "ArduPlane_Tests__MissionItemTypes__items.txt"
    if path.is_file():
        return load_mission_file(path)
    home = MissionItem.home(-35.363262, 149.165237, 584.0)
    wps = [
        MissionItem.waypoint(-35.36 + i * 1e-4, 149.16, 40.0, Frame.GLOBAL_RELATIVE_ALT)
        for i in range(9)
    ]
    return [item.with_seq(seq) for seq, item in enumerate([home, *wps])]


@contextmanager
def mavsdk_vehicle(port: int) -> Iterator[list[tuple[Any, list[Any]]]]:
    """A MAVSDK autopilot (sysid 1, compid 1) on udpin; yields the missions it received."""
    mavsdk = pytest.importorskip("mavsdk")
    server_module = pytest.importorskip("mavsdk.plugins.mission_raw_server.mission_raw_server")
    received: list[tuple[Any, list[Any]]] = []
    arrived = threading.Event()

    def on_mission(result: Any, plan: Any, user_data: Any) -> None:
        received.append((result, list(plan.mission_items)))
        arrived.set()

    cfg = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.AUTOPILOT)
    with mavsdk.Mavsdk(cfg) as instance:
        instance.add_any_connection(f"udpin://127.0.0.1:{port}")
        server = server_module.MissionRawServer(instance.server_component())
        server.subscribe_incoming_mission(on_mission)
        yield received
        arrived.wait(5.0)


def as_item(raw: Any) -> MissionItem:
    return MissionItem(
        seq=raw.seq, frame=raw.frame, command=raw.command, current=raw.current,
        autocontinue=raw.autocontinue, param1=raw.param1, param2=raw.param2,
        param3=raw.param3, param4=raw.param4, x=raw.x, y=raw.y, z=raw.z,
        mission_type=raw.mission_type,
    )  # fmt: skip


def test_mavsdk_mission_raw_server_receives_exactly_our_items() -> None:
    items = sample_mission()
    port = free_udp_port()
    with mavsdk_vehicle(port) as received:
        with connect(f"udpout:127.0.0.1:{port}", heartbeat_timeout_s=10.0) as client:
            result = client.upload(items)
        assert result.verified and result.skipped_seqs == ()  # MAVSDK keeps seq 0 as sent
    assert len(received) == 1
    status, raw_items = received[0]
    assert status.name == "SUCCESS"
    got = [as_item(raw) for raw in raw_items]
    assert len(got) == len(items)
    for sent, back in zip(items, got, strict=True):
        assert back.seq == sent.seq
        assert item_differences(sent, back) == [], f"seq {sent.seq}"


def test_mavproxy_upload_to_our_mock_leaves_the_files_items_in_state(tmp_path: Path) -> None:
    if not MAVPROXY.is_file():
        pytest.skip("mavproxy.py is not installed in this environment")
    items = sample_mission()
    mission_file = tmp_path / "mission.waypoints"
    mission_file.write_text(write_waypoints(items))
    state = tmp_path / "vehicle.waypoints"
    with MockAutopilot("udpin:127.0.0.1:0", state_path=state) as autopilot:
        _, port = autopilot.address
        command = [
            sys.executable, str(MAVPROXY), f"--master=udpout:127.0.0.1:{port}", "--no-state",
            "--non-interactive", "--mav20", "--target-system", "1", "--target-component", "1",
            "--cmd", f"set requireexit True; wp load {mission_file}; repeat add 4 exit",
        ]  # fmt: skip
        # MAVProxy always exits 1: judge by the vehicle's state, not the exit code.
        subprocess.run(
            command, capture_output=True, text=True, timeout=60, cwd=tmp_path, check=False
        )
    stored = load_mission_file(state)
    assert len(stored) == len(items)
    for sent, kept in zip(items, stored, strict=True):
        # MAVProxy encodes lat/lon with int(), not round(): up to 1 degE7 step (1.1 cm) lower.
        assert abs(sent.x - kept.x) <= 1 and abs(sent.y - kept.y) <= 1, f"seq {sent.seq}"
        exact = [d for d in item_differences(sent, kept) if not d.startswith(("x ", "y "))]
        assert exact == [], f"seq {sent.seq}"
