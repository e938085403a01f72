"""Files we write load in pymavlink's MAVWPLoader (behind MAVProxy's `wp load`), item for item."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from hypothesis import given, settings

from mission.formats.waypoints import read_waypoints, write_waypoints
from mission.items import MissionItem, to_float32
from tests.mission.support import mission_files, missions, same_float

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavwp


def _load_with_pymavlink(path: Path) -> list[Any]:
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    return [loader.wp(i) for i in range(loader.count())]


def _assert_pymavlink_matches(path: Path, items: list[MissionItem]) -> None:
    loaded = _load_with_pymavlink(path)
    assert len(loaded) == len(items)
    for seq, (theirs, ours) in enumerate(zip(loaded, items, strict=True)):
        where = f"item {seq}"
        assert theirs.seq == seq, where
        assert theirs.command == ours.command, where
        assert theirs.frame == ours.frame, where
        assert theirs.current == ours.current, where
        assert theirs.autocontinue == ours.autocontinue, where
        assert round(theirs.x * 1e7) == ours.x, where
        assert round(theirs.y * 1e7) == ours.y, where
        # pymavlink keeps the text's float64; the wire (float32) carries exactly our value.
        assert to_float32(theirs.z) == ours.z, where
        for name in ("param1", "param2", "param3", "param4"):
            theirs_32 = to_float32(getattr(theirs, name))
            assert same_float(theirs_32, getattr(ours, name)), f"{where} {name}"


def test_real_missions_rewritten_load_in_pymavlink(tmp_path: Path) -> None:
    for source in mission_files():
        items = read_waypoints(source.read_bytes().decode())
        target = tmp_path / f"{source.stem}.waypoints"
        target.write_text(write_waypoints(items))
        _assert_pymavlink_matches(target, items)


@settings(max_examples=40, deadline=None)
@given(missions())
def test_random_missions_load_in_pymavlink(items: list[MissionItem]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "random.waypoints"
        path.write_text(write_waypoints(items))
        _assert_pymavlink_matches(path, items)
