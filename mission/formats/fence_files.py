"""Fence and rally files: QGC WPL 110 item lists (what MAVProxy's `fence load` / `rally load`
read and `fence save` / `rally save` write), or the `geoFence` / `rallyPoints` of a `.plan`.

Unlike a mission file, a fence or rally `.waypoints` has no home row: seq 0 is the first fence
(rally) item. The items are checked as the autopilot would check them (`mission.geofence`), and
errors name the file's line (or the `.plan`'s JSON path).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mission.formats.errors import WaypointsFormatError
from mission.formats.files import mission_format, read_mission_text
from mission.formats.qgc_plan import read_plan
from mission.formats.waypoints import HEADER, read_waypoints
from mission.geofence import (
    FenceError,
    as_fence_type,
    fence_from_items,
    fence_items,
    rally_from_items,
    rally_items,
)
from mission.items import MissionItem, MissionType


def read_fence_waypoints(text: str) -> list[MissionItem]:
    """Fence items (mission_type FENCE) from QGC WPL 110 text; WaypointsFormatError."""
    return _checked(text, fence_from_items, MissionType.FENCE)


def read_rally_waypoints(text: str) -> list[MissionItem]:
    """Rally items (mission_type RALLY) from QGC WPL 110 text; WaypointsFormatError."""
    return _checked(text, rally_from_items, MissionType.RALLY)


def load_fence_file(path: Path | str) -> list[MissionItem]:
    """The fence items of a `.waypoints` fence file or of a `.plan`'s geoFence."""
    fmt = mission_format(path)
    text = read_mission_text(path)
    if fmt == "plan":
        return _plan_items(lambda: fence_items(read_plan(text).fence()))
    return read_fence_waypoints(text)


def load_rally_file(path: Path | str) -> list[MissionItem]:
    """The rally items of a `.waypoints` rally file or of a `.plan`'s rallyPoints."""
    fmt = mission_format(path)
    text = read_mission_text(path)
    if fmt == "plan":
        return _plan_items(lambda: rally_items(read_plan(text).rally()))
    return read_rally_waypoints(text)


def _checked(
    text: str, parse: Callable[[Sequence[MissionItem]], Any], mission_type: int
) -> list[MissionItem]:
    items = read_waypoints(text)
    try:
        parse(items)
    except FenceError as exc:
        line = _item_lines(text)[exc.index] if exc.index is not None else 1
        field = exc.field.partition(".")[2]
        raise WaypointsFormatError(line, f"{field + ': ' if field else ''}{exc.reason}") from None
    return as_fence_type(items, mission_type)


def _plan_items(build: Callable[[], list[MissionItem]]) -> list[MissionItem]:
    try:
        return build()
    except FenceError as exc:  # pragma: no cover - read_plan checks the sections first
        raise WaypointsFormatError(1, str(exc)) from None


def _item_lines(text: str) -> list[int]:
    """The 1-based line of each item row (blank and `#` lines are not rows)."""
    rows = []
    for number, raw in enumerate(text.removeprefix("\ufeff").splitlines(), start=1):
        line = raw.strip()
        if number == 1 and line == HEADER:
            continue
        if line and not line.startswith("#"):
            rows.append(number)
    return rows
