"""`.waypoints` (QGC WPL 110): real ArduPilot files, round trips, forgiving and strict reading."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.formats.waypoints import (
    WaypointsFormatError,
    format_e7,
    format_float,
    read_waypoints,
    write_waypoints,
)
from mission.items import Command, Frame, MissionItem, to_float32
from tests.mission.support import (
    assert_same_items,
    finite_floats,
    int32s,
    mission_files,
    missions,
)

HEADER = "QGC WPL 110\n"
HOME = "0\t1\t0\t16\t0\t0\t0\t0\t-35.3632620\t149.1652370\t584.09\t1\n"
WAYPOINT = "1\t0\t3\t16\t0\t2.5\t0\t0\t-35.3626560\t149.1650720\t20\t1\n"


def _read_file(path: Path) -> str:
    return path.read_bytes().decode("utf-8")  # keeps CRLF as it is in the file


def test_every_ardupilot_file_reads_and_round_trips() -> None:
    files = mission_files()
    assert len(files) == 7
    for path in files:
        items = read_waypoints(_read_file(path))
        data_rows = [
            line
            for line in _read_file(path).splitlines()[1:]
            if line.strip() and not line.lstrip().startswith("#")
        ]
        assert len(items) == len(data_rows), path.name
        assert [item.seq for item in items] == list(range(len(items)))
        again = read_waypoints(write_waypoints(items))
        assert_same_items(again, items)


def test_known_values_from_the_terrain_file() -> None:
    [path] = [p for p in mission_files() if "TerrainDBPreArm" in p.name]
    items = read_waypoints(_read_file(path))
    home, first = items[0], items[1]
    assert (home.command, home.frame, home.current) == (16, 0, 1)
    assert (home.x, home.y, home.z) == (-353633515, 1491652412, to_float32(585.05))
    assert (first.frame, first.command) == (10, 16)
    assert (first.x, first.y, first.z) == (-353628060, 1491584802, 100.0)


def test_parachute_file_with_mixed_spaces_and_tabs() -> None:
    [path] = [p for p in mission_files() if "Parachute" in p.name]
    items = read_waypoints(_read_file(path))
    assert [item.command for item in items] == [16, 22, 208]
    assert items[2].param1 == 2.0


def test_comments_and_blank_lines_are_skipped() -> None:
    text = HEADER + "# a comment\n\n   # indented comment\n" + HOME + "\r\n" + WAYPOINT
    items = read_waypoints(text)
    assert len(items) == 2
    assert items[1].param2 == 2.5


def test_crlf_and_bom() -> None:
    text = "\ufeff" + (HEADER + HOME + WAYPOINT).replace("\n", "\r\n")
    assert read_waypoints(text) == read_waypoints(HEADER + HOME + WAYPOINT)


def test_command_zero_home_row_reads_as_waypoint() -> None:
    items = read_waypoints(HEADER + HOME.replace("\t16\t", "\t0\t", 1))
    assert items[0].command == Command.NAV_WAYPOINT


def test_command_zero_after_home_is_refused() -> None:
    row = WAYPOINT.replace("\t16\t", "\t0\t", 1)
    with pytest.raises(WaypointsFormatError, match="line 3: command 0 is not a MAV_CMD"):
        read_waypoints(HEADER + HOME + row)


def test_gaps_in_seq_are_renumbered_in_file_order() -> None:
    text = HEADER + HOME + WAYPOINT.replace("1\t", "5\t", 1)
    assert [item.seq for item in read_waypoints(text)] == [0, 1]


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        ("QGC WPL 100\n" + HOME, 1, "header"),
        ("", 1, "header"),
        (HEADER + HOME + "1\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\n", 3, "12 fields"),
        (HEADER + HOME + WAYPOINT.replace("\t3\t", "\t3.0\t", 1), 3, "frame"),
        (HEADER + HOME + WAYPOINT.replace("\t16\t", "\tx\t", 1), 3, "command"),
        (HEADER + HOME + WAYPOINT.replace("-35.3626560", "abc"), 3, "latitude"),
        (HEADER + HOME + WAYPOINT.replace("\t20\t", "\tnan\t"), 3, "altitude"),
        (HEADER + HOME + WAYPOINT.replace("2.5", "inf"), 3, "param2"),
        (HEADER + HOME + WAYPOINT.replace("2.5", "1e39"), 3, "float32"),
        (HEADER + HOME + WAYPOINT.replace("-35.3626560", "300"), 3, "int32"),
        (HEADER + HOME + WAYPOINT.replace("-35.3626560", "123"), 3, "latitude (x) 123.0 deg"),
        (HEADER + HOME + WAYPOINT.replace("-35.3626560", "-90.0000001"), 3, "-90..90"),
        (HEADER + HOME + WAYPOINT.replace("149.1650720", "180.5"), 3, "longitude (y) 180.5"),
        (HEADER + HOME.replace("149.1652370", "-181"), 2, "outside -180..180"),
        (HEADER + HOME + WAYPOINT.replace("-35.3626560", "NaN"), 3, "latitude (x) cannot be NaN"),
        (HEADER + HOME + WAYPOINT.replace("149.1650720", "nan"), 3, "longitude (y) cannot be NaN"),
        (HEADER + HOME + WAYPOINT.replace("\t3\t", "\t99\t", 1), 3, "frame 99 is not a MAV_FRAME"),
        (HEADER + HOME + WAYPOINT.replace("\t3\t", "\t13\t", 1), 3, "frame 13"),  # reserved
        (HEADER + HOME + WAYPOINT.replace("\t16\t", "\t9999\t", 1), 3, "command 9999"),
        (HEADER + HOME + HOME, 3, "seq 0 does not follow seq 0"),
        (HEADER + WAYPOINT + HOME, 3, "must increase"),
        (HEADER + HOME + WAYPOINT.replace("\t1\n", "\t256\n"), 3, "autocontinue"),
        (HEADER + "# c\n" + HOME.replace("\t1\t0\t", "\t-1\t0\t", 1), 3, "current"),
    ],
)
def test_malformed_rows_name_the_line(text: str, line: int, reason: str) -> None:
    with pytest.raises(WaypointsFormatError) as exc:
        read_waypoints(text)
    assert exc.value.line == line
    assert reason in str(exc.value)
    assert str(exc.value).startswith(f"line {line}:")


def test_nan_params_round_trip() -> None:
    item = MissionItem.waypoint(-35.0, 149.0, 50.0, Frame.GLOBAL_RELATIVE_ALT_INT)
    item = replace(item, param4=math.nan)
    text = write_waypoints([item])
    assert "\tNaN\t" in text
    assert math.isnan(read_waypoints(text)[0].param4)


def test_writer_uses_tabs_lf_and_eight_decimals() -> None:
    item = MissionItem.home(-35.3633515, 149.1652412, 585.05)
    text = write_waypoints([item])
    header, row, end = text.split("\n")
    assert (header, end) == ("QGC WPL 110", "")
    fields = row.split("\t")
    assert len(fields) == 12
    assert fields[8:11] == ["-35.36335150", "149.16524120", "585.050000"]


@pytest.mark.parametrize(
    ("field", "value"), [("frame", 256), ("command", -1), ("x", 2**31), ("autocontinue", 9999)]
)
def test_writer_refuses_values_mavlink_cannot_carry(field: str, value: int) -> None:
    item = replace(MissionItem.home(1.0, 2.0, 3.0), **{field: value})
    with pytest.raises(ValueError, match=f"item 0: {field}"):
        write_waypoints([item])
    with pytest.raises(ValueError, match="NaN"):
        write_waypoints([replace(item, **{field: 0}, z=math.nan)])


def test_writer_renumbers_from_zero() -> None:
    items = [MissionItem.home(1.0, 2.0, 3.0).with_seq(7), MissionItem.return_to_launch()]
    rows = write_waypoints(items).splitlines()[1:]
    assert [row.split("\t")[0] for row in rows] == ["0", "1"]


@settings(max_examples=150, deadline=None)
@given(missions())
def test_random_missions_round_trip_exactly(items: list[MissionItem]) -> None:
    assert_same_items(read_waypoints(write_waypoints(items)), items)


@settings(max_examples=300, deadline=None)
@given(int32s)
def test_e7_text_round_trip(value: int) -> None:
    text = format_e7(value)
    assert len(text.split(".")[1]) == 8
    row = f"0\t0\t2\t178\t0\t0\t0\t0\t{text}\t{text}\t0\t1\n"  # x/y not a position
    item = read_waypoints(HEADER + row)[0]
    assert (item.x, item.y) == (value, value)


@settings(max_examples=300, deadline=None)
@given(finite_floats)
def test_float32_text_round_trip(value: float) -> None:
    text = format_float(value)
    assert "e" not in text.lower()
    assert len(text.split(".")[1]) >= 6
    assert to_float32(float(text)) == value  # as a reader (or pymavlink + the wire) reads it
    assert len(text.strip("-0.").replace(".", "")) <= 9  # float32 shortest: <= 9 digits


@settings(max_examples=100, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_float64_text_round_trip(value: float) -> None:
    text = format_float(value)
    if abs(value) < 3e38 and to_float32(value) == value:
        assert to_float32(float(text)) == value  # float32 values get float32 text
    else:
        assert float(text) == value


def test_items_hold_float32_and_files_show_short_text() -> None:
    row = "0\t1\t0\t16\t0\t0\t0\t0\t-35.3632620\t149.1652370\t584.090027\t1\n"
    item = read_waypoints(HEADER + row)[0]
    assert item.z == to_float32(584.09) == to_float32(584.090027)
    assert write_waypoints([item]).split("\t")[10] == "584.090000"
