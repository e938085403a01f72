"""What both file readers refuse in an item whose fields parsed: numbers MAVLink does not define,
and positions off the globe.

- `frame` must be a `MAV_FRAME` value and `command` a `MAV_CMD` value (ArduPilot's dialect, a
  superset of common); a vehicle would refuse anything else with `UNSUPPORTED_FRAME` or
  `UNSUPPORTED`, long after the file was accepted.
- A positioned command in a global frame (NAV_WAYPOINT in GLOBAL_RELATIVE_ALT_INT, ...) has a
  latitude in -90..90 and a longitude in -180..180 degrees.
Each problem is a `(field, reason)` pair, the field one of `frame`, `command`, `x`, `y`; the
readers turn it into an error naming the line (or JSON path) and their own field name.
"""

from __future__ import annotations

from mission.items import (
    DEG_E7,
    command_name,
    frame_name,
    has_position,
    is_known_command,
    is_known_frame,
)

MAX_LAT_E7 = 90 * DEG_E7
MAX_LON_E7 = 180 * DEG_E7


def item_problem(frame: int, command: int, x: int, y: int) -> tuple[str, str] | None:
    """The first `(field, reason)` that makes the item unusable, or None."""
    if not is_known_frame(frame):
        return "frame", f"{frame} is not a MAV_FRAME value"
    if not is_known_command(command):
        return "command", f"{command} is not a MAV_CMD value"
    if has_position(frame, command):
        where = f"{command_name(command)} in {frame_name(frame)}"
        if not -MAX_LAT_E7 <= x <= MAX_LAT_E7:
            return "x", f"{x / DEG_E7} deg is outside -90..90 ({where})"
        if not -MAX_LON_E7 <= y <= MAX_LON_E7:
            return "y", f"{y / DEG_E7} deg is outside -180..180 ({where})"
    return None
