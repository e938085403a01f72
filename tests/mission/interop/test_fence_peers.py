"""Our fence and rally files in MAVProxy: `fence load` / `rally load` into the mock autopilot
leave exactly our items in its fence and rally lists."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mission.formats.fence_files import read_fence_waypoints, read_rally_waypoints
from mission.formats.waypoints import write_waypoints
from mission.geofence import (
    FenceCircle,
    FencePolygon,
    GeoFence,
    RallyPoint,
    fence_items,
    rally_items,
)
from mission.items import MissionItem, MissionType
from mission.link.compare import item_differences
from mission.mock import MockAutopilot

pytestmark = pytest.mark.interop

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"
FENCE = GeoFence(
    polygons=(
        FencePolygon(((-35.36, 149.16), (-35.36, 149.175), (-35.372, 149.175), (-35.372, 149.16))),
    ),
    circles=(FenceCircle(-35.365, 149.165, 120.0), FenceCircle(-35.368, 149.17, 75.5)),
)
RALLY = [RallyPoint(-35.361, 149.161, 50.0), RallyPoint(-35.371, 149.174, 65.25)]


def _mavproxy(port: int, command: str, cwd: Path) -> str:
    argv = [
        sys.executable, str(MAVPROXY), f"--master=udpout:127.0.0.1:{port}", "--no-state",
        "--non-interactive", "--mav20", "--target-system", "1", "--target-component", "1",
        "--cmd", f"set requireexit True; {command}; repeat add 4 exit",
    ]  # fmt: skip
    # MAVProxy always exits 1: judge by the vehicle's lists, not the exit code.
    done = subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=cwd, check=False)
    return done.stdout


def _assert_same(sent: list[MissionItem], kept: list[MissionItem]) -> None:
    assert len(kept) == len(sent)
    for want, got in zip(sent, kept, strict=True):
        # MAVProxy encodes lat/lon with int(), not round(): up to 1 degE7 step lower.
        assert abs(want.x - got.x) <= 1 and abs(want.y - got.y) <= 1, f"seq {want.seq}"
        exact = [d for d in item_differences(want, got) if not d.startswith(("x ", "y "))]
        assert exact == [], f"seq {want.seq}"


def test_mavproxy_fence_load_and_rally_load_of_our_files(tmp_path: Path) -> None:
    if not MAVPROXY.is_file():
        pytest.skip("mavproxy.py is not installed in this environment")
    fence_file, rally_file = tmp_path / "fence.waypoints", tmp_path / "rally.waypoints"
    fence_file.write_text(write_waypoints(fence_items(FENCE)))
    rally_file.write_text(write_waypoints(rally_items(RALLY)))
    fence_sent = read_fence_waypoints(fence_file.read_text())
    rally_sent = read_rally_waypoints(rally_file.read_text())
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        _, port = autopilot.address
        # One MAVProxy per list: the mock takes one upload at a time (a second MISSION_COUNT
        # from the same GCS restarts its transfer), so the two loads must not overlap.
        fence_out = _mavproxy(port, f"fence load {fence_file}", tmp_path)
        rally_out = _mavproxy(port, f"rally load {rally_file}", tmp_path)
        fence_kept = autopilot.mission(MissionType.FENCE)
        rally_kept = autopilot.mission(MissionType.RALLY)
    assert f"Loaded {len(fence_sent)} fence items" in fence_out, fence_out
    assert f"Loaded {len(rally_sent)} rally items" in rally_out, rally_out
    _assert_same(fence_sent, fence_kept)
    _assert_same(rally_sent, rally_kept)
    assert autopilot.mission() == []  # nothing went to the mission list
