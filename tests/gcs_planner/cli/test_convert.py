"""`gcs-planner convert IN OUT`: by extension, normalising rewrite, exit 2 on bad files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from gcs_planner.cli.main import main
from mission.formats import load_mission_file, read_plan
from tests.mission.support import assert_same_items, mission_files


def _copy(source: Path, folder: Path, name: str) -> Path:
    target = folder / name
    shutil.copy(source, target)
    return target


def test_waypoints_to_plan_and_back(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for source in mission_files():
        original = load_mission_file(source)
        wpl = _copy(source, tmp_path, f"{source.stem}.waypoints")
        plan = tmp_path / f"{source.stem}.plan"
        back = tmp_path / f"{source.stem}-back.waypoints"
        assert main(["convert", str(wpl), str(plan)]) == 0
        assert json.loads(plan.read_text())["fileType"] == "Plan"
        assert main(["convert", str(plan), str(back)]) == 0
        assert_same_items(load_mission_file(back), original, check_current=False)
    assert "wrote" in capsys.readouterr().out


def test_waypoints_to_waypoints_normalises(tmp_path: Path) -> None:
    [source] = [p for p in mission_files() if "Parachute" in p.name]  # CRLF, spaces and tabs
    messy = _copy(source, tmp_path, "messy.waypoints")
    clean = tmp_path / "clean.waypoints"
    assert main(["convert", str(messy), str(clean)]) == 0
    data = clean.read_bytes()
    assert b"\r" not in data and b"  " not in data
    assert all(len(row.split(b"\t")) == 12 for row in data.splitlines()[1:])
    assert_same_items(load_mission_file(clean), load_mission_file(messy))
    # Normalising is idempotent: in place, byte for byte.
    before = clean.read_bytes()
    assert main(["convert", str(clean), str(clean)]) == 0
    assert clean.read_bytes() == before


def test_plan_to_plan_keeps_fields_and_autopilot_option(tmp_path: Path) -> None:
    source = mission_files()[0]
    plan = tmp_path / "a.plan"
    assert main(["convert", str(source), str(plan), "--autopilot", "px4"]) == 0
    document = json.loads(plan.read_text())
    document["mission"]["cruiseSpeed"] = 21.0
    document["geoFence"]["circles"] = [{"circle": {"center": [1, 2], "radius": 30}}]
    plan.write_text(json.dumps(document))
    again = tmp_path / "b.plan"
    assert main(["convert", str(plan), str(again)]) == 0
    result = read_plan(again.read_text())
    assert (result.firmware_type, result.cruise_speed_m_s) == (12, 21.0)
    assert result.geofence["circles"] == document["geoFence"]["circles"]


@pytest.mark.parametrize(
    ("content", "name", "message"),
    [
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\n", "bad.waypoints", "line 2: expected 12 fields"),
        ("QGC WPL 110\n0\t1\t0\t16.5\t0\t0\t0\t0\t1\t2\t3\t1\n", "bad.waypoints", "line 2"),
        ("hello\n", "bad.waypoints", "line 1"),
        ('{"fileType": "Plan", "version": 1, "mission": []}', "bad.plan", "mission"),
        ("{not json", "bad.plan", "line 1, column 2"),
    ],
)
def test_malformed_input_exits_2_with_the_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, name: str, message: str
) -> None:
    source = tmp_path / name
    source.write_text(content)
    target = tmp_path / "out.plan" if name.endswith(".waypoints") else tmp_path / "out.waypoints"
    assert main(["convert", str(source), str(target)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(source) in err
    assert "Traceback" not in err
    assert not target.exists()


def test_missing_file_and_unknown_extension_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["convert", str(tmp_path / "nope.waypoints"), str(tmp_path / "x.plan")]) == 2
    assert "cannot read" in capsys.readouterr().err
    source = _copy(mission_files()[0], tmp_path, "a.waypoints")
    assert main(["convert", str(source), str(tmp_path / "x.kml")]) == 2
    assert "extension" in capsys.readouterr().err


def test_convert_is_listed_in_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "convert" in capsys.readouterr().out


def test_autopilot_rules_are_reported_as_warnings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    [source] = [p for p in mission_files() if "copter_terrain" in p.name]  # frame 10 items
    assert main(["convert", str(source), str(tmp_path / "a.plan"), "--autopilot", "px4"]) == 0
    err = capsys.readouterr().err
    assert "warning: px4 would refuse this mission" in err
    assert "frame GLOBAL_TERRAIN_ALT (terrain)" in err  # named, not "frame 10"
    assert main(["convert", str(source), str(tmp_path / "b.plan"), "--autopilot", "ardupilot"]) == 0
    assert "warning" not in capsys.readouterr().err


HOME_ROW = "0\t1\t0\t16\t0\t0\t0\t0\t-35.3632620\t149.1652370\t584.09\t1\n"


@pytest.mark.parametrize(
    ("row", "message"),
    [
        (
            "1\t0\t3\t16\t0\t0\t0\t0\t123.0\t149.0\t30\t1",
            "line 3: latitude (x) 123.0 deg is outside",
        ),
        ("1\t0\t3\t16\t0\t0\t0\t0\t-35.0\t-200.5\t30\t1", "line 3: longitude (y)"),
        ("1\t0\t3\t16\t0\t0\t0\t0\tnan\t149.0\t30\t1", "line 3: latitude (x) cannot be NaN"),
        ("1\t0\t42\t16\t0\t0\t0\t0\t-35.0\t149.0\t30\t1", "line 3: frame 42 is not a MAV_FRAME"),
        ("1\t0\t3\t4242\t0\t0\t0\t0\t-35.0\t149.0\t30\t1", "line 3: command 4242 is not a MAV_CMD"),
    ],
)
def test_rows_no_vehicle_would_fly_exit_2_naming_line_and_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], row: str, message: str
) -> None:
    source = tmp_path / "bad.waypoints"
    source.write_text("QGC WPL 110\n" + HOME_ROW + row + "\n")
    assert main(["convert", str(source), str(tmp_path / "out.plan")]) == 2
    err = capsys.readouterr().err
    assert f"bad.waypoints: {message}" in err and "Traceback" not in err
    assert not (tmp_path / "out.plan").exists()


def test_plan_items_off_the_globe_exit_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "good.waypoints"
    good.write_text("QGC WPL 110\n" + HOME_ROW + "1\t0\t3\t16\t0\t0\t0\t0\t-35.0\t149.0\t30\t1\n")
    plan = tmp_path / "m.plan"
    assert main(["convert", str(good), str(plan)]) == 0
    document = json.loads(plan.read_text())
    document["mission"]["items"][0]["params"][4] = 123.0
    plan.write_text(json.dumps(document))
    assert main(["convert", str(plan), str(tmp_path / "back.waypoints")]) == 2
    assert "mission.items[0].params[4]: 123.0 deg is outside -90..90" in capsys.readouterr().err


def test_autopilot_is_case_insensitive(tmp_path: Path) -> None:
    good = tmp_path / "good.waypoints"
    good.write_text("QGC WPL 110\n" + HOME_ROW)
    assert main(["convert", str(good), str(tmp_path / "m.plan"), "--autopilot", "PX4"]) == 0
    assert json.loads((tmp_path / "m.plan").read_text())["mission"]["firmwareType"] == 12
