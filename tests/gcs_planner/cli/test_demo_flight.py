"""`gcs-planner demo` flies the mission on a real mock over loopback UDP at a speed-up: halfway
a threat pops up on the path ahead, the vehicle is re-routed in the air and lands at the goal,
never entering a collision zone; the track, the report and the figure are written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gcs_planner.cli.demo_flight import point_along, track_local
from gcs_planner.cli.main import main
from gcs_planner.planning.defaults import demo_scenario
from gcs_planner.replan.conflict import Cylinder, leg_clearance_m
from gcs_planner.replan.planning import threats_of
from mission.mock.track import read_track

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_the_demo_flies_is_rerouted_in_the_air_and_lands_at_the_goal(
    tmp_path: Path, profile: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--out", str(tmp_path), "--profile", profile]) == 0
    out = capsys.readouterr().out
    report = json.loads((tmp_path / "flight.json").read_text())
    replan = report["replan"]
    assert replan["outcome"] == "rerouted", replan["reason"]
    assert replan["conflict"] is not None  # the pop-up was on the path still to fly
    assert "upload+verify" in replan["procedure"] and replan["timeline"]["active_at"]
    assert report["landed"] is True

    samples = read_track(tmp_path / "flight.csv")
    assert len(samples) == report["track_samples"] > 100
    # the vehicle reached the end of the new mission: its last item (the landing) is current
    assert samples[-1].current_seq == replan["mission_items"] - 1
    scenario = demo_scenario()
    track = track_local(tmp_path / "flight.csv", scenario)
    goal = np.array([scenario.goal.x_m, scenario.goal.y_m])
    assert np.hypot(*(track[-1, :2] - goal)) < 5.0
    popup = Cylinder(**report["popup_threat"])
    threats = [*threats_of(scenario), popup]
    assert leg_clearance_m(track, threats, scenario.uav.diameter_m).min() > 0

    assert (tmp_path / "flight.png").read_bytes()[:8] == PNG_MAGIC
    progress = [line for line in out.splitlines() if line.startswith("flight ")]
    assert len(progress) > 10 and "to go" in progress[0]
    timeline = out.split("re-plan timeline:")[1]
    for name in ("requested_at", "position_at", "planned_at", "uploaded_at", "active_at"):
        assert name in timeline
    assert "outcome       rerouted" in timeline
    assert "landed (disarmed)" in out.split("re-plan timeline:")[1]


def test_no_fly_stops_after_the_upload(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path), "--no-fly"]) == 0
    assert "uploaded and verified" in capsys.readouterr().out
    assert not (tmp_path / "flight.csv").exists()


def test_a_point_along_a_polyline_is_measured_horizontally() -> None:
    polyline = np.array([[0.0, 0.0, 100.0], [300.0, 0.0, 500.0], [300.0, 400.0, 0.0]])
    assert point_along(polyline, 150.0) == pytest.approx([150.0, 0.0, 300.0])
    assert point_along(polyline, 500.0) == pytest.approx([300.0, 200.0, 250.0])
    assert point_along(polyline, 10_000.0) == pytest.approx([300.0, 400.0, 0.0])
