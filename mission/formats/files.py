"""Mission files on disk: the format is chosen by the file's extension.

`.waypoints`, `.txt` and `.mission` are QGC WPL 110 text, `.plan` is QGroundControl JSON. A file
with another extension is read by its content (`QGC WPL` header or a JSON object); writing one
is refused. The item lists have home at seq 0 in both formats.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from mission.formats.errors import MissionFormatError
from mission.formats.qgc_plan import FIRMWARE_ARDUPILOT, VEHICLE_QUADROTOR, read_plan, write_plan
from mission.formats.waypoints import HEADER, read_waypoints, write_waypoints
from mission.items import MissionItem

WAYPOINTS_SUFFIXES = frozenset({".waypoints", ".txt", ".mission"})
PLAN_SUFFIXES = frozenset({".plan"})


def mission_format(path: Path | str) -> str:
    """'waypoints' or 'plan' from the extension; MissionFormatError for any other extension."""
    suffix = Path(path).suffix.lower()
    if suffix in WAYPOINTS_SUFFIXES:
        return "waypoints"
    if suffix in PLAN_SUFFIXES:
        return "plan"
    known = ", ".join(sorted(WAYPOINTS_SUFFIXES | PLAN_SUFFIXES))
    raise MissionFormatError(f"{path}: unknown mission file extension {suffix!r} (use {known})")


def read_mission_text(path: Path | str) -> str:
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")  # numbers are ASCII; only comments can be affected


def parse_mission_text(text: str, fmt: str) -> list[MissionItem]:
    """Items from text in the format 'waypoints' or 'plan'."""
    if fmt == "plan":
        return read_plan(text).items
    return read_waypoints(text)


def load_mission_file(path: Path | str) -> list[MissionItem]:
    """Read a `.waypoints` or `.plan` file into items (home at seq 0)."""
    text = read_mission_text(path)
    try:
        fmt = mission_format(path)
    except MissionFormatError:
        fmt = "plan" if text.lstrip("\ufeff \t\r\n").startswith("{") else "waypoints"
        if fmt == "waypoints" and not text.lstrip("\ufeff").startswith(HEADER):
            raise
    return parse_mission_text(text, fmt)


def format_mission_text(
    items: Sequence[MissionItem],
    fmt: str,
    *,
    firmware_type: int = FIRMWARE_ARDUPILOT,
    vehicle_type: int = VEHICLE_QUADROTOR,
    cruise_speed_m_s: float = 15.0,
    hover_speed_m_s: float = 5.0,
) -> str:
    if fmt == "plan":
        return write_plan(
            items,
            firmware_type=firmware_type,
            vehicle_type=vehicle_type,
            cruise_speed_m_s=cruise_speed_m_s,
            hover_speed_m_s=hover_speed_m_s,
        )
    return write_waypoints(items)


def save_mission_file(
    path: Path | str,
    items: Sequence[MissionItem],
    *,
    firmware_type: int = FIRMWARE_ARDUPILOT,
    vehicle_type: int = VEHICLE_QUADROTOR,
    cruise_speed_m_s: float = 15.0,
    hover_speed_m_s: float = 5.0,
) -> Path:
    """Write items to `path` in the format its extension names; returns the path."""
    target = Path(path)
    text = format_mission_text(
        items,
        mission_format(target),
        firmware_type=firmware_type,
        vehicle_type=vehicle_type,
        cruise_speed_m_s=cruise_speed_m_s,
        hover_speed_m_s=hover_speed_m_s,
    )
    target.write_text(text, encoding="utf-8", newline="\n")
    return target
