"""Mission files on disk: format by extension, content sniffing, errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from mission.formats import (
    MissionFormatError,
    WaypointsFormatError,
    load_mission_file,
    mission_format,
    save_mission_file,
)
from mission.items import Frame, MissionItem, renumber
from tests.mission.support import assert_same_items, mission_files


def _items() -> list[MissionItem]:
    return renumber(
        [
            MissionItem.home(47.3977507, 8.5456074, 488.0),
            MissionItem.takeoff(47.3977507, 8.5456074, 25.0, Frame.GLOBAL_RELATIVE_ALT_INT),
            MissionItem.waypoint(47.3991990, 8.5462145, 30.0, Frame.GLOBAL_RELATIVE_ALT_INT),
            MissionItem.land(47.3991990, 8.5462145, Frame.GLOBAL_RELATIVE_ALT_INT),
        ]
    )


@pytest.mark.parametrize("name", ["m.waypoints", "m.txt", "m.plan", "M.PLAN"])
def test_save_then_load_by_extension(tmp_path: Path, name: str) -> None:
    path = save_mission_file(tmp_path / name, _items(), firmware_type=12)
    assert_same_items(load_mission_file(path), _items())
    text = path.read_text()
    if name.lower().endswith(".plan"):
        assert json.loads(text)["mission"]["firmwareType"] == 12
    else:
        assert text.startswith("QGC WPL 110\n")


def test_real_files_load(tmp_path: Path) -> None:
    for source in mission_files():
        assert load_mission_file(source)[0].seq == 0


def test_unknown_extension_is_sniffed_on_read_and_refused_on_write(tmp_path: Path) -> None:
    plan = save_mission_file(tmp_path / "a.plan", _items())
    wpl = save_mission_file(tmp_path / "a.waypoints", _items())
    for source in (plan, wpl):
        odd = tmp_path / f"{source.stem}_{source.suffix[1:]}.bin"
        shutil.copy(source, odd)
        assert_same_items(load_mission_file(odd), _items())
    with pytest.raises(MissionFormatError, match="extension"):
        save_mission_file(tmp_path / "a.kml", _items())
    (tmp_path / "junk.bin").write_text("hello\n")
    with pytest.raises(MissionFormatError, match="extension"):
        load_mission_file(tmp_path / "junk.bin")


def test_malformed_file_error_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.waypoints"
    path.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\n")
    with pytest.raises(WaypointsFormatError) as exc:
        load_mission_file(path)
    assert exc.value.line == 2


def test_mission_format_names() -> None:
    assert mission_format("x.waypoints") == "waypoints"
    assert mission_format(Path("dir.plan/x.Plan")) == "plan"
    with pytest.raises(MissionFormatError):
        mission_format("x.json")
