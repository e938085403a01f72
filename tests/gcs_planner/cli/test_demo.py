"""`gcs-planner demo` runs the whole pipeline and leaves the mission on the (mock) vehicle."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs_planner.cli.main import main
from mission.formats.fence_files import read_fence_waypoints, read_rally_waypoints
from mission.formats.qgc_plan import read_plan
from mission.formats.waypoints import read_waypoints
from mission.geofence import fence_from_items, rally_from_items


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_demo_plans_exports_and_uploads_a_verified_mission(
    tmp_path: Path, profile: str, capsys: pytest.CaptureFixture[str]
) -> None:
    # The flight and re-plan are tested in test_demo_flight.py.
    assert main(["demo", "--out", str(tmp_path), "--profile", profile, "--no-fly"]) == 0
    out = capsys.readouterr().out
    assert "uploaded and verified" in out
    table = out.split("read back from the vehicle:")[1]
    rows = [row for row in table.splitlines() if row[:4].strip().isdigit()]
    assert "NAV_TAKEOFF" in table and "NAV_WAYPOINT" in table  # names, not 22 and 16
    assert "GLOBAL_RELATIVE_ALT_INT" in table
    if profile == "ardupilot":  # seq 0 is its home, the mission starts at seq 1
        assert rows[1].startswith("   1  NAV_TAKEOFF")
        assert "home row was not sent" not in out
    else:  # PX4 has no home item: it would fly one; the take-off is its seq 0
        assert rows[0].startswith("   0  NAV_TAKEOFF")
        assert "home row was not sent" in out

    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "feasible" and report["feasible"] is True
    for name in ("plot.png", "mission.plan", "path.geojson", "path.kml"):
        assert (tmp_path / name).stat().st_size > 0

    exported = read_waypoints((tmp_path / "mission.waypoints").read_text())
    stored = read_waypoints((tmp_path / "vehicle.waypoints").read_text())
    assert len(stored) == len(exported) > 3
    # seq 0 is home, which the vehicle keeps as its own (PX4's state file has it in front of
    # the mission it holds); every other item must be identical.
    assert stored[1:] == exported[1:]
    assert len(rows) == len(exported) - (profile == "px4")

    # The plan's fence and rally points: files MAVProxy loads, the .plan QGC shows, the vehicle.
    fence = fence_from_items(read_fence_waypoints((tmp_path / "fence.waypoints").read_text()))
    rally = rally_from_items(read_rally_waypoints((tmp_path / "rally.waypoints").read_text()))
    assert len(fence.polygons) == 1 and len(fence.circles) >= 1 and len(rally) == 2
    plan_file = read_plan((tmp_path / "mission.plan").read_text())
    assert plan_file.fence() == fence and len(plan_file.rally()) == 2
    assert report["fence"]["path_inside"] is True
    assert len(report["fence"]["circles"]) + len(report["fence"]["left_out"]) == 6
    count = len(fence.polygons[0].vertices_deg) + len(fence.circles)
    assert f"uploaded and verified the fence: {count} items" in out
    assert "uploaded and verified the rally: 2 items" in out
