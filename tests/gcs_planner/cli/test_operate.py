"""`gcs-planner monitor` and `command`: output, exit codes 0 / 1 / 2, real sockets and processes."""

from __future__ import annotations

import json
import os
import selectors
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs_planner.cli.main import main
from mission.formats import write_waypoints
from mission.link.messages import MavResult
from mission.mock import MockAutopilot
from mission.mock.kinematics import distance_m
from mission.mock.track import read_track
from tests.mission.mock.flying import HOME, mission

CLI = [sys.executable, "-m", "gcs_planner"]
STATE_FIELDS = {
    "connected",
    "last_heartbeat_s",
    "autopilot",
    "vehicle_type",
    "armed",
    "mode",
    "position",
    "velocity_m_s",
    "heading_deg",
    "mission",
    "last_reached_seq",
    "battery",
    "fence",
}


@pytest.fixture
def vehicle() -> Iterator[MockAutopilot]:
    with MockAutopilot("udpin:127.0.0.1:0", home=HOME, speedup=50.0) as autopilot:
        yield autopilot


def run(*argv: str) -> int:
    return main(list(argv))


def test_monitor_json_prints_one_state_object_per_second(
    vehicle: MockAutopilot, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run("monitor", "--connect", vehicle.connect_url, "--duration-s", "2.2", "--json") == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4  # at 0, 1, 2 and 2.2 s
    records = [json.loads(line) for line in lines]
    assert all(set(record) >= STATE_FIELDS for record in records)
    last = records[-1]
    assert last["connected"] and last["autopilot"] == "ardupilotmega"
    assert last["mode"] == "STABILIZE" and last["armed"] is False
    assert set(last["position"]) == {"lat_deg", "lon_deg", "alt_amsl_m", "alt_rel_m"}
    assert set(last["velocity_m_s"]) == {"north", "east", "down"}
    assert set(last["mission"]) == {"current_seq", "total", "state"}
    assert set(last["battery"]) == {"voltage_v", "remaining_pct"}
    assert last["fence"] == {"breached": False, "breach_count": 0}


def test_monitor_text_lines_and_no_vehicle_exits_1(
    vehicle: MockAutopilot, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run("monitor", "--connect", vehicle.connect_url, "--duration-s", "1") == 0
    out = capsys.readouterr().out
    assert "ardupilotmega/quadrotor" in out and "STABILIZE" in out and "disarmed" in out
    nobody = "udpout:127.0.0.1:9"
    assert run("monitor", "--connect", nobody, "--heartbeat-timeout-s", "0.3") == 1
    assert "no heartbeat from system 1" in capsys.readouterr().err


def test_commands_exit_0_when_accepted_and_1_when_refused(
    vehicle: MockAutopilot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = vehicle.connect_url
    assert run("command", "--connect", url, "start") == 1  # no mission
    assert "MISSION_START refused: COMMAND_ACK FAILED" in capsys.readouterr().err
    plan = tmp_path / "m.waypoints"
    plan.write_text(write_waypoints(mission([(3000, 0, 40), (3000, 3000, 40)])))
    assert run("upload", str(plan), "--connect", url) == 0
    assert run("command", "--connect", url, "arm") == 0
    assert run("command", "--connect", url, "START") == 0
    out = capsys.readouterr().out
    assert "arm: ACCEPTED" in out and "start: ACCEPTED" in out
    deadline = time.monotonic() + 10.0
    while vehicle.vehicle.sim.landed and time.monotonic() < deadline:
        time.sleep(0.05)
    assert run("command", "--connect", url, "disarm") == 1  # in flight
    assert "COMMAND_ACK FAILED" in capsys.readouterr().err
    for action in ("hold", "resume", "rtl", "land"):
        assert run("command", "--connect", url, action) == 0
    assert run("command", "--connect", url, "set-current", "3") == 0
    assert vehicle.vehicle.sim.current_seq == 3
    assert run("command", "--connect", url, "set-current", "30") == 1
    assert MavResult.FAILED.name in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["command", "--connect", "udpout:127.0.0.1:9", "fly"], "invalid choice"),
        (["command", "--connect", "udpout:127.0.0.1:9", "set-current"], "N: set-current needs"),
        (["command", "--connect", "udpout:127.0.0.1:9", "arm", "3"], "N: only set-current"),
        (["command", "--connect", "udpout:127.0.0.1:9", "set-current", "x"], "invalid int"),
        (["command", "--connect", "udpout:127.0.0.1:9", "set-current", "-1"], "N: must be"),
        (["command", "--connect", "udpout:127.0.0.1", "arm"], "--connect"),
        (["monitor", "--connect", "udpout:127.0.0.1:9", "--duration-s", "0"], "--duration-s"),
        (["mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--speedup", "0"], "--speedup"),
        (
            ["mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--track", "/no/such/dir/t.csv"],
            "--track",
        ),
        (
            ["command", "--connect", "udpout:127.0.0.1:9", "arm", "--target-system", "300"],
            "--target-system",
        ),
    ],
)
def test_bad_input_exits_2_naming_it(
    argv: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert exit_code(argv) == 2
    assert field in capsys.readouterr().err


def exit_code(argv: list[str]) -> int | str | None:
    """`main`'s code, also when argparse exits by itself (usage errors)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def read_line(proc: subprocess.Popen[str], timeout_s: float) -> str:
    assert proc.stdout is not None
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        if not sel.select(timeout_s):
            raise AssertionError(f"no output within {timeout_s} s")
    return proc.stdout.readline()


def test_a_mock_process_flies_what_the_cli_commands_and_a_silent_vehicle_ends_monitor(
    tmp_path: Path,
) -> None:
    track = tmp_path / "track.csv"
    plan = tmp_path / "m.waypoints"
    plan.write_text(write_waypoints(mission([(1500, 0, 40)], speed_m_s=20.0)))
    argv = [*CLI, "mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--speedup", "100"]
    argv += [f"--home={','.join(map(str, HOME))}", "--track", str(track), "--cruise-m-s", "15"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    ) as mock:
        try:
            url = read_line(mock, 30.0).split("connect with ")[1].rstrip(")\n")
            for command in (["upload", str(plan)], ["command", "arm"], ["command", "start"]):
                assert main([command[0], "--connect", url, *command[1:]]) == 0
            monitor = subprocess.Popen(
                [*CLI, "monitor", "--connect", url, "--json"],
                stdout=subprocess.PIPE,
                text=True,
                env=env,
            )
            with monitor:
                records = [json.loads(read_line(monitor, 30.0)) for _ in range(3)]
                deadline = time.monotonic() + 20.0
                while time.monotonic() < deadline:
                    rows = read_track(track)
                    if rows and rows[-1].current_seq == 4 and rows[-1].alt_amsl_m == HOME[2]:
                        break
                    time.sleep(0.1)
                mock.send_signal(signal.SIGTERM)
                mock.communicate(timeout=10)
                rest, _ = monitor.communicate(timeout=30)
        finally:
            if mock.poll() is None:
                mock.kill()
    assert monitor.returncode == 1  # the vehicle went silent
    assert records[0]["connected"] and records[-1]["mode"] == "AUTO"
    assert json.loads(rest.splitlines()[-1])["connected"] is False
    rows = read_track(track)
    assert {row.mode for row in rows} >= {"STABILIZE", "AUTO"}
    assert max(row.alt_amsl_m for row in rows) == pytest.approx(HOME[2] + 40, abs=0.05)
    assert distance_m(rows[-1].lat_deg, rows[-1].lon_deg, *HOME[:2]) < 2.5  # RTL: back home
    assert rows[-1].alt_amsl_m == HOME[2]
