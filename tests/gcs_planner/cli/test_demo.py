"""`gcs-planner demo` runs the whole pipeline and leaves the mission on the (mock) vehicle."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs_planner.cli.main import main
from mission.formats.waypoints import read_waypoints


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_demo_plans_exports_and_uploads_a_verified_mission(
    tmp_path: Path, profile: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--out", str(tmp_path), "--profile", profile]) == 0
    out = capsys.readouterr().out
    assert "uploaded and verified" in out

    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "feasible" and report["feasible"] is True
    for name in ("plot.png", "mission.plan", "path.geojson", "path.kml"):
        assert (tmp_path / name).stat().st_size > 0

    exported = read_waypoints((tmp_path / "mission.waypoints").read_text())
    stored = read_waypoints((tmp_path / "vehicle.waypoints").read_text())
    assert len(stored) == len(exported) > 3
    # seq 0 is home, which the vehicle keeps as its own; every other item must be identical.
    assert stored[1:] == exported[1:]
