"""`gcs-planner replan`: bad input exits 2 with a message naming the option; against a flying
mock (a real CLI process, real loopback UDP) a pop-up threat ahead is rerouted (exit 0, the
report says so, the vehicle holds the new mission) and one enclosing the vehicle is
infeasible (exit 1, the vehicle holds)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs_planner.cli.main import main
from mission.mock import MockAutopilot
from tests.gcs_planner.replan.flights import east_of_home_m, wait_for, x_of_vehicle
from tests.gcs_planner.replan.scenes import START_Y_M, straight_mission, write_scenario
from tests.mission.mock.flying import HOME

CLI = [sys.executable, "-m", "gcs_planner"]
SPEEDUP = 10.0


@pytest.fixture
def scenario_file(tmp_path: Path) -> Path:
    return write_scenario(tmp_path / "flat.json")


@pytest.mark.parametrize(
    ("threat", "message"),
    [
        ("1000,500,-50", "--add-threat radius_m: must be positive, got -50"),
        ("1000,500,0", "--add-threat radius_m: must be positive"),
        ("1000,500", "is not X,Y,R[,TOP]"),
        ("1000,north,50", "--add-threat y_m: 'north' is not a number"),
        ("1000,500,nan", "--add-threat radius_m: must be a finite number"),
        ("1000,500,1e12", "--add-threat radius_m: Input should be less than or equal to"),
    ],
)
def test_a_bad_threat_exits_2_naming_it(
    threat: str, message: str, scenario_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["replan", str(scenario_file), "--connect", "udpout:127.0.0.1:9", "--add-threat", threat]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ([], "--add-threat: give at least one new threat"),
        (["--add-threat", "1,2,3", "--remove-threat", "4"], "no threat 4"),
        (["--add-threat", "1,2,3", "--connect", "udpout:127.0.0.1:99999"], "--connect: connection"),
    ],
)
def test_other_bad_input_exits_2(
    extra: list[str], message: str, scenario_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replan", str(scenario_file), "--connect", "udpout:127.0.0.1:9", *extra]) == 2
    assert message in capsys.readouterr().err


def test_a_negative_radius_exits_2_from_a_real_process(scenario_file: Path) -> None:
    done = subprocess.run(
        [*CLI, "replan", str(scenario_file), "--connect", "udpout:127.0.0.1:9",
         "--add-threat", "1000,500,-5"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode == 2
    assert "radius_m: must be positive" in done.stderr and "Traceback" not in done.stderr


@pytest.fixture
def vehicle(tmp_path: Path) -> Iterator[MockAutopilot]:
    from mission.link.vehicle_link import open_vehicle_link

    with MockAutopilot("udpin:127.0.0.1:0", home=HOME, speedup=SPEEDUP) as autopilot:
        with open_vehicle_link(autopilot.connect_url) as link:
            with link.mission_client() as client:
                client.upload(straight_mission("ardupilot"))
            commander = link.commander()
            commander.arm()
            commander.start()
            commander.close()
            state = wait_for(link, lambda s: east_of_home_m(s) > 100)
        autopilot.x_at_start = x_of_vehicle(state)  # type: ignore[attr-defined]
        yield autopilot


def replan_cli(
    scenario: Path, url: str, threat: str, report: Path
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, "replan", str(scenario), "--connect", url, "--add-threat", threat, "--upload",
         "--report", str(report), "--time-scale", str(SPEEDUP)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip


def test_a_threat_ahead_is_rerouted_and_uploaded(
    vehicle: MockAutopilot, scenario_file: Path, tmp_path: Path
) -> None:
    report = tmp_path / "report.json"
    before = vehicle.uploads_accepted
    done = replan_cli(scenario_file, vehicle.connect_url, f"2300,{START_Y_M},150", report)
    assert done.returncode == 0, done.stderr
    result = json.loads(report.read_text(encoding="utf-8"))
    assert result["outcome"] == "rerouted"
    assert set(result["timeline"]) == {"requested_at", "position_at", "planned_at",
                                       "uploaded_at", "active_at"}  # fmt: skip
    assert all(result["timeline"].values())
    assert result["from_position"]["age_s"] >= 0
    assert vehicle.uploads_accepted == before + 1
    assert len(vehicle.mission()) == result["mission_items"]
    assert "outcome    rerouted" in done.stdout


def test_a_threat_enclosing_the_vehicle_exits_1_and_it_holds(
    vehicle: MockAutopilot, scenario_file: Path, tmp_path: Path
) -> None:
    report = tmp_path / "report.json"
    done = replan_cli(scenario_file, vehicle.connect_url, f"1500,{START_Y_M},1400", report)
    assert done.returncode == 1, done.stderr
    result = json.loads(report.read_text(encoding="utf-8"))
    assert result["outcome"] == "infeasible" and result["policy_applied"] == "hold"
    assert vehicle.vehicle.mode in {"BRAKE", "LOITER"}
