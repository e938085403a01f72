"""`gcs-planner upload/download/clear/mock-autopilot`: exit codes, messages, real sockets."""

from __future__ import annotations

import dataclasses
import os
import selectors
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_planner.cli.main import main
from mission.formats import load_mission_file, write_waypoints
from mission.items import Command, Frame, MissionItem, MissionType, renumber
from mission.link.compare import mission_differences
from mission.mock import NO_ANSWER, MockAutopilot
from mission.mock.autopilot import DEFAULT_HOME
from mission.profiles import PLACEHOLDER_HOME

CLI = [sys.executable, "-m", "gcs_planner"]


def mission(n: int = 5) -> list[MissionItem]:
    home = MissionItem.home(-35.363262, 149.165237, 584.0)
    wps = [
        MissionItem.waypoint(-35.36 + i * 1e-4, 149.16, 30.0, Frame.GLOBAL_RELATIVE_ALT)
        for i in range(n - 1)
    ]
    return [item.with_seq(seq) for seq, item in enumerate([home, *wps])]


@pytest.fixture
def mission_file(tmp_path: Path) -> Path:
    path = tmp_path / "plan.waypoints"
    path.write_text(write_waypoints(mission()))
    return path


def test_upload_download_clear_against_the_mock(
    mission_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        url = autopilot.connect_url
        assert main(["upload", str(mission_file), "--connect", url]) == 0
        assert "uploaded 5 items" in capsys.readouterr().out
        assert autopilot.mission() == mission()
        out = tmp_path / "back.waypoints"
        assert main(["download", "--connect", url, "--out", str(out)]) == 0
        skip = frozenset({0})  # ArduPilot's own home
        assert mission_differences(mission(), load_mission_file(out), skip) == []
        assert main(["clear", "--connect", url]) == 0
        assert autopilot.mission() == []


def test_upload_of_a_plan_file_over_tcp(tmp_path: Path) -> None:
    pytest.importorskip("mission.formats.qgc_plan")
    from mission.formats import save_mission_file

    plan = save_mission_file(tmp_path / "m.plan", mission())
    with MockAutopilot("tcpin:127.0.0.1:0", profile="px4") as autopilot:
        assert main(["upload", str(plan), "--connect", autopilot.connect_url]) == 0
        assert mission_differences(mission()[1:], autopilot.mission()) == []  # no home to PX4


@pytest.mark.parametrize(
    ("reject", "cause"),
    [("NO_SPACE", "NO_SPACE"), ("DENIED", "DENIED"), ("UNSUPPORTED_FRAME", "UNSUPPORTED_FRAME")],
)
def test_refused_upload_exits_1_with_the_cause_in_one_line(
    reject: str, cause: str, mission_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from mission.mock import parse_reject

    with MockAutopilot("udpin:127.0.0.1:0", reject=parse_reject(reject)) as autopilot:
        code = main(["upload", str(mission_file), "--connect", autopilot.connect_url])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert len(err.splitlines()) == 1
    assert err.startswith("gcs-planner: upload failed:") and cause in err


def test_silent_vehicle_exits_1_with_a_timeout(
    mission_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with MockAutopilot("udpin:127.0.0.1:0", reject=NO_ANSWER) as autopilot:
        argv = ["upload", str(mission_file), "--connect", autopilot.connect_url]
        code = main([*argv, "--timeout-s", "0.2", "--retries", "2"])
    assert code == 1
    assert "timeout" in capsys.readouterr().err


def test_no_vehicle_exits_1(mission_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        url = autopilot.connect_url
    code = main(["upload", str(mission_file), "--connect", url, "--heartbeat-timeout-s", "0.3"])
    assert code == 1
    assert "no heartbeat" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["upload", "missing.waypoints", "--connect", "udpout:127.0.0.1:9"], "FILE"),
        (["upload", "{file}", "--connect", "udpout:127.0.0.1"], "--connect"),
        (["upload", "{file}", "--connect", "bogus:1:2"], "--connect"),
        (
            ["upload", "{file}", "--connect", "udpout:127.0.0.1:9", "--timeout-s", "0"],
            "--timeout-s",
        ),
        (["upload", "{file}", "--connect", "udpout:127.0.0.1:9", "--retries", "-1"], "--retries"),
        (
            ["upload", "{file}", "--connect", "udpout:127.0.0.1:9", "--target-system", "300"],
            "--target-system",
        ),
        (["download", "--connect", "udpout:127.0.0.1:9", "--out", "x.csv"], "--out"),
        (["mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--home", "1,2"], "--home"),
        (["mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--reject", "NOPE"], "--reject"),
        (["mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--loss", "2"], "loss"),
        (["mock-autopilot", "--listen", "udp:127.0.0.1"], "--listen"),
        (["mock-autopilot", "--listen", "udpin:127.0.0.1:70000"], "--listen"),
        (["upload", "{file}", "--connect", "udpout:127.0.0.1:99999"], "--connect"),
    ],
)
def test_bad_input_exits_2_naming_the_field(
    argv: list[str], field: str, mission_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = [a.replace("{file}", str(mission_file)) for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_bad_mission_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.waypoints"
    bad.write_text("not a mission\n")
    assert main(["upload", str(bad), "--connect", "udpout:127.0.0.1:9"]) == 2
    assert "FILE" in capsys.readouterr().err


def read_line(proc: subprocess.Popen[str], timeout_s: float) -> str:
    assert proc.stdout is not None
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stdout, selectors.EVENT_READ)
        if not sel.select(timeout_s):
            raise AssertionError(f"no output within {timeout_s} s")
    return proc.stdout.readline()


def test_mock_autopilot_command_prints_its_address_keeps_state_and_stops_on_sigterm(
    mission_file: Path, tmp_path: Path
) -> None:
    state = tmp_path / "vehicle.waypoints"
    argv = [*CLI, "mock-autopilot", "--listen", "udpin:127.0.0.1:0", "--profile", "px4"]
    argv += ["--state", str(state), "--seed", "3"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    ) as proc:
        try:
            line = read_line(proc, 30.0)
            assert "listening on udpin:127.0.0.1:" in line
            url = line.split("connect with ")[1].rstrip(")\n")
            assert main(["upload", str(mission_file), "--connect", url]) == 0
            # PX4 holds the mission without the home row; its state file has its own in front.
            stored = load_mission_file(state)
            assert stored[0] == MissionItem.home(*DEFAULT_HOME) and stored[1:] == mission()[1:]
            assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
        finally:
            proc.send_signal(signal.SIGTERM)
            out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0
    assert "stopped" in out


def test_mock_loads_its_state_file_at_start(tmp_path: Path) -> None:
    state = tmp_path / "vehicle.waypoints"
    state.write_text(write_waypoints(mission(4)))
    with MockAutopilot("udpin:127.0.0.1:0", profile="px4", state_path=state) as autopilot:
        assert autopilot.mission() == renumber(mission(4)[1:])  # PX4 stores no home item
        out = tmp_path / "back.waypoints"
        assert main(["download", "--connect", autopilot.connect_url, "--out", str(out)]) == 0
    assert mission_differences(mission(4), load_mission_file(out), frozenset({0})) == []


def test_fence_upload_goes_to_the_fence_list(tmp_path: Path) -> None:
    fence = [dataclasses.replace(item, command=5003) for item in mission(4)]
    path = tmp_path / "fence.waypoints"
    path.write_text(write_waypoints(fence))
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        argv = ["upload", str(path), "--connect", autopilot.connect_url, "--mission-type", "fence"]
        assert main(argv) == 0
        assert [i.command for i in autopilot.mission(MissionType.FENCE)] == [5003] * 4
        assert autopilot.mission() == []


def test_upload_of_a_file_with_a_position_off_the_globe_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.waypoints"
    rows = write_waypoints(mission(3)).splitlines()
    rows[2] = rows[2].replace("-35.36000000", "123.00000000")
    bad.write_text("\n".join(rows) + "\n")
    assert main(["upload", str(bad), "--connect", "udpout:127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "line 3: latitude (x) 123.0 deg is outside -90..90" in err


def test_upload_shows_progress_and_resends_on_a_terminal(
    mission_file: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    with MockAutopilot("udpin:127.0.0.1:0", loss=0.3, seed=4) as autopilot:
        assert main(["upload", str(mission_file), "--connect", autopilot.connect_url]) == 0
    captured = capsys.readouterr()
    assert "] item 5/5, " in captured.err and " re-sends" in captured.err
    assert "reading the mission back" in captured.err
    assert "uploaded 5 items" in captured.out


def test_upload_is_quiet_when_stderr_is_not_a_terminal(
    mission_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        assert main(["upload", str(mission_file), "--connect", autopilot.connect_url]) == 0
    assert capsys.readouterr().err == ""


def test_a_listening_link_that_hears_nothing_says_how_to_reach_a_listening_mock(
    mission_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["upload", str(mission_file), "--connect", "udp:127.0.0.1:0"]
    assert main([*argv, "--heartbeat-timeout-s", "0.3"]) == 1
    err = capsys.readouterr().err
    assert "no heartbeat" in err and "use --connect udpout:HOST:PORT" in err


def test_a_second_mock_on_the_same_port_refuses_to_start(tmp_path: Path) -> None:
    with MockAutopilot("udpin:127.0.0.1:0") as first:
        _, port = first.address
        for scheme in ("udpin", "udp"):
            done = subprocess.run(
                [*CLI, "mock-autopilot", "--listen", f"{scheme}:127.0.0.1:{port}"],
                capture_output=True,
                text=True,
                timeout=60,
                check=False,
            )
            assert done.returncode == 1, done.stdout
            assert "already in use" in done.stderr and "listening" not in done.stdout
        # the first one still holds the whole mission protocol
        path = tmp_path / "m.waypoints"
        path.write_text(write_waypoints(mission(6)))
        assert main(["upload", str(path), "--connect", first.connect_url]) == 0


def test_two_mock_processes_cannot_share_a_port(tmp_path: Path) -> None:
    argv = [*CLI, "mock-autopilot", "--listen", "udpin:127.0.0.1:0"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    ) as proc:
        try:
            line = read_line(proc, 30.0)
            port = line.split("connect with udpout:127.0.0.1:")[1].rstrip(")\n")
            second = subprocess.run(
                [*CLI, "mock-autopilot", "--listen", f"udpin:127.0.0.1:{port}"],
                capture_output=True,
                text=True,
                timeout=60,
                check=False,
            )
            assert second.returncode == 1 and "already in use" in second.stderr
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.communicate(timeout=10)


def demo_mission(profile: str) -> list[MissionItem]:
    """What `plan`/`demo` export: the builder's home row, take-off, speed, waypoints, RTL."""
    import numpy as np

    from mission.builder import build_mission
    from mission.options import MissionOptions

    path = np.column_stack([np.linspace(0.0, 1500.0, 31), np.zeros(31), np.full(31, 250.0)])
    options = MissionOptions(autopilot=profile, speed_m_s=12.0)
    lat_deg, lon_deg, _ = DEFAULT_HOME
    built = build_mission(path, lat_deg, lon_deg, lambda x, y: x * 0 + 100.0, None, options)
    return built.items


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_upload_of_a_demo_mission_sends_the_home_row_only_to_ardupilot(
    profile: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    items = demo_mission(profile)
    assert items[0].frame == Frame.GLOBAL and items[1].command == Command.NAV_TAKEOFF
    path = tmp_path / "demo.waypoints"
    path.write_text(write_waypoints(items))
    with MockAutopilot("udpin:127.0.0.1:0", profile=profile) as autopilot:
        assert main(["upload", str(path), "--connect", autopilot.connect_url]) == 0
        stored = autopilot.mission()
    out = capsys.readouterr().out
    assert "verified by read-back" in out
    if profile == "ardupilot":
        assert stored == items and f"uploaded {len(items)} items" in out
    else:
        assert stored[0].command == Command.NAV_TAKEOFF  # the take-off is the first item flown
        assert mission_differences(renumber(items[1:]), stored) == []
        assert f"uploaded {len(items) - 1} items" in out and "home row not sent" in out


def test_autopilot_option_overrides_the_heartbeat_with_a_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    items = demo_mission("ardupilot")
    path = tmp_path / "demo.waypoints"
    path.write_text(write_waypoints(items))
    with MockAutopilot("udpin:127.0.0.1:0", profile="px4") as autopilot:
        url = autopilot.connect_url
        assert main(["upload", str(path), "--connect", url, "--autopilot", "ArduPilot"]) == 0
        assert mission_differences(items, autopilot.mission()) == []  # as told: home row too
        assert "warning: the vehicle's heartbeat says px4" in capsys.readouterr().err
        assert main(["upload", str(path), "--connect", url, "--autopilot", "px4"]) == 0
        assert autopilot.mission()[0].command == Command.NAV_TAKEOFF
        assert "warning" not in capsys.readouterr().err


def test_unknown_autopilot_option_exits_2(
    mission_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["upload", str(mission_file), "--connect", "udpout:127.0.0.1:9", "--autopilot", "apm"]
    with pytest.raises(SystemExit) as exited:  # argparse's own exit for a bad choice
        main(argv)
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert "--autopilot: invalid choice: 'apm'" in err and "Traceback" not in err


def test_download_from_px4_writes_a_valid_waypoints_file_with_a_home_row(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    items = demo_mission("px4")
    path = tmp_path / "demo.waypoints"
    path.write_text(write_waypoints(items))
    out = tmp_path / "back.waypoints"
    with MockAutopilot("udpin:127.0.0.1:0", profile="px4") as autopilot:
        url = autopilot.connect_url
        assert main(["upload", str(path), "--connect", url]) == 0
        assert main(["download", "--connect", url, "--out", str(out)]) == 0
        assert "placeholder home row" in capsys.readouterr().out
        back = load_mission_file(out)
        assert back[0] == PLACEHOLDER_HOME and back[1].command == Command.NAV_TAKEOFF
        assert mission_differences(items, back, frozenset({0})) == []
        # Uploading the downloaded file again gives the vehicle the same mission.
        before = autopilot.mission()
        assert main(["upload", str(out), "--connect", url]) == 0
        assert autopilot.mission() == before
