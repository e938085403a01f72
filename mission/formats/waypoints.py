"""`.waypoints` files (QGC WPL 110), the format of Mission Planner, QGroundControl and MAVProxy.

One header line `QGC WPL 110`, then one row per item, tab separated:
`seq current frame command param1 param2 param3 param4 x(lat) y(lon) z(alt) autocontinue`.
Row 0 is the home position (ArduPilot overwrites it with its own home on upload).

Writing: tabs, `\\n` line ends, seq renumbered from 0 in list order, lat/lon with 8 decimals
formatted from the degE7 integer (so they read back to the same integer), params and altitude
with the shortest decimal text that reads back to the same float32 (at least 6 decimals), NaN
params as `NaN`.

Reading is as strict as pymavlink on structure and as forgiving as the files in the wild:
- the first line must be `QGC WPL 110` (a UTF-8 byte order mark and surrounding blanks are ignored);
- CRLF or LF line ends, fields split on any run of spaces/tabs, blank lines and `#` comment
  lines are skipped;
- every row has exactly 12 fields; seq, current, frame, command and autocontinue are integers
  (`1.0` is refused, as pymavlink refuses it), the rest are decimal numbers (`0` is fine);
  params may be NaN, lat/lon/alt must be finite;
- frame and command must be MAV_FRAME / MAV_CMD values, and a positioned command in a global
  frame must have a latitude in -90..90 and a longitude in -180..180 (`item_checks`);
- a command-0 row at seq 0 is a Mission Planner home row and reads as NAV_WAYPOINT (16);
- seq numbers must strictly increase down the file (a repeated or decreasing seq means a
  spliced or corrupted file and is refused); gaps are allowed and, as pymavlink does, items are
  renumbered 0, 1, 2... in file order.
Every error is a `WaypointsFormatError` naming the 1-based line and the reason.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import replace
from decimal import ROUND_HALF_EVEN, Decimal, InvalidOperation

import numpy as np

from mission.formats.errors import WaypointsFormatError
from mission.formats.item_checks import item_problem
from mission.items import (
    DEG_E7,
    INT32_MAX,
    INT32_MIN,
    Command,
    MissionItem,
    renumber,
    to_float32,
)

HEADER = "QGC WPL 110"
FIELD_COUNT = 12

_INT_RE = re.compile(r"[+-]?\d+")
_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NAN_WORDS = frozenset({"nan", "+nan", "-nan"})
_INT_FIELDS = {0: ("seq", 0xFFFF), 1: ("current", 0xFF), 2: ("frame", 0xFF), 3: ("command", 0xFFFF)}
_FIELD_NAMES = {"frame": "frame", "command": "command", "x": "latitude (x)", "y": "longitude (y)"}


def read_waypoints(text: str) -> list[MissionItem]:
    """Parse QGC WPL 110 text into mission items numbered from 0 (row 0 is home)."""
    lines = text.removeprefix("\ufeff").splitlines()
    if not lines or lines[0].strip() != HEADER:
        found = lines[0].strip()[:40] if lines else ""
        raise WaypointsFormatError(1, f"expected the header {HEADER!r}, found {found!r}")
    items: list[MissionItem] = []
    last_seq = -1
    for number, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        item = _parse_row(line.split(), number)
        if item.seq <= last_seq:
            raise WaypointsFormatError(
                number, f"seq {item.seq} does not follow seq {last_seq}: seq must increase"
            )
        last_seq = item.seq
        if not items and item.seq == 0 and item.command == 0:
            # Mission Planner writes its home row with command 0.
            item = replace(item, command=int(Command.NAV_WAYPOINT))
        items.append(item)
    return renumber(items)


def write_waypoints(items: Sequence[MissionItem]) -> str:
    """Write items as QGC WPL 110 text; seq is renumbered from 0 in list order."""
    rows = [HEADER]
    for seq, item in enumerate(items):
        _check_writable(item, seq)
        fields = [
            str(seq),
            str(int(item.current)),
            str(int(item.frame)),
            str(int(item.command)),
            format_float(item.param1),
            format_float(item.param2),
            format_float(item.param3),
            format_float(item.param4),
            format_e7(item.x),
            format_e7(item.y),
            format_float(item.z, allow_nan=False),
            str(int(item.autocontinue)),
        ]
        rows.append("\t".join(fields))
    return "\n".join(rows) + "\n"


def _check_writable(item: MissionItem, seq: int) -> None:
    limits = (("current", 0xFF), ("frame", 0xFF), ("command", 0xFFFF), ("autocontinue", 0xFF))
    for name, top in limits:
        value = int(getattr(item, name))
        if not 0 <= value <= top:
            raise ValueError(f"item {seq}: {name} {value} is outside 0..{top}")
    for name in ("x", "y"):
        if not INT32_MIN <= int(getattr(item, name)) <= INT32_MAX:
            raise ValueError(f"item {seq}: {name} does not fit int32 degE7")


def format_e7(value: int) -> str:
    """Degrees from a degE7 integer with 8 decimals, digit for digit (no float rounding)."""
    sign = "-" if value < 0 else ""
    whole, frac = divmod(abs(int(value)), DEG_E7)
    return f"{sign}{whole}.{frac:07d}0"


def format_float(value: float, allow_nan: bool = True) -> str:
    """The shortest positional decimal that reads back to the same value, >= 6 decimals.

    Item params and altitudes are float32 values (as on the wire): for those the shortest text
    of the float32 is written ("558.986", not "558.9860229492188"); other floats keep float64.
    """
    if math.isnan(value):
        if not allow_nan:
            raise ValueError("an altitude cannot be NaN")
        return "NaN"
    if math.isinf(value):
        raise ValueError(f"{value} cannot be written to a mission file")
    number = float(value)
    if _is_float32(number):
        text = np.format_float_positional(np.float32(number), unique=True, trim="-")
    else:
        text = np.format_float_positional(number, unique=True, trim="-")
    whole, _, frac = text.partition(".")
    return f"{whole}.{frac.ljust(6, '0')}"


def _is_float32(number: float) -> bool:
    try:
        return to_float32(number) == number
    except ValueError:
        return False


def parse_e7(token: str, line: int, name: str) -> int:
    """Degrees text -> degE7 integer, rounded half-even on the exact decimal (no float step)."""
    if token.lower() in _NAN_WORDS:
        raise WaypointsFormatError(line, f"{name} cannot be NaN")
    if not _FLOAT_RE.fullmatch(token):
        raise WaypointsFormatError(line, f"{name} {token!r} is not a decimal number")
    try:
        value = int(Decimal(token).scaleb(7).to_integral_value(rounding=ROUND_HALF_EVEN))
    except InvalidOperation as exc:  # pragma: no cover - the regex admits only finite numbers
        raise WaypointsFormatError(line, f"{name} {token!r} is not a number") from exc
    if not INT32_MIN <= value <= INT32_MAX:
        raise WaypointsFormatError(line, f"{name} {token} deg does not fit int32 degE7")
    return value


def _parse_row(fields: list[str], line: int) -> MissionItem:
    if len(fields) != FIELD_COUNT:
        raise WaypointsFormatError(line, f"expected {FIELD_COUNT} fields, found {len(fields)}")
    ints = {name: _parse_int(fields[i], line, name, top) for i, (name, top) in _INT_FIELDS.items()}
    params = [_parse_float(fields[i], line, f"param{i - 3}", allow_nan=True) for i in range(4, 8)]
    try:
        item = _item(fields, line, ints, params)
    except ValueError as exc:  # a value MISSION_ITEM_INT cannot carry (float32 overflow)
        if isinstance(exc, WaypointsFormatError):
            raise
        raise WaypointsFormatError(line, str(exc)) from None
    command = item.command
    if item.seq == 0 and command == 0:
        command = Command.NAV_WAYPOINT  # Mission Planner's home row, see read_waypoints
    problem = item_problem(item.frame, command, item.x, item.y)
    if problem is not None:
        field, reason = problem
        raise WaypointsFormatError(line, f"{_FIELD_NAMES[field]} {reason}")
    return item


def _item(fields: list[str], line: int, ints: dict[str, int], params: list[float]) -> MissionItem:
    return MissionItem(
        seq=ints["seq"],
        current=ints["current"],
        frame=ints["frame"],
        command=ints["command"],
        param1=params[0],
        param2=params[1],
        param3=params[2],
        param4=params[3],
        x=parse_e7(fields[8], line, "latitude (x)"),
        y=parse_e7(fields[9], line, "longitude (y)"),
        z=_parse_float(fields[10], line, "altitude (z)", allow_nan=False),
        autocontinue=_parse_int(fields[11], line, "autocontinue", 0xFF),
    )


def _parse_int(token: str, line: int, name: str, top: int) -> int:
    if not _INT_RE.fullmatch(token):
        raise WaypointsFormatError(line, f"{name} {token!r} is not an integer")
    value = int(token)
    if not 0 <= value <= top:
        raise WaypointsFormatError(line, f"{name} {value} is outside 0..{top}")
    return value


def _parse_float(token: str, line: int, name: str, allow_nan: bool) -> float:
    if token.lower() in _NAN_WORDS:
        if allow_nan:
            return math.nan
        raise WaypointsFormatError(line, f"{name} cannot be NaN")
    if not _FLOAT_RE.fullmatch(token):
        raise WaypointsFormatError(line, f"{name} {token!r} is not a decimal number")
    value = float(token)
    if math.isinf(value):
        raise WaypointsFormatError(line, f"{name} {token!r} is out of range")
    return value
