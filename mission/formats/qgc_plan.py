"""QGroundControl `.plan` files (JSON): `fileType` Plan, `version` 1, mission `version` 2.

Home is handled as QGroundControl handles it: it is `mission.plannedHomePosition`
`[lat, lon, AMSL m]`, not an entry of `mission.items`. In the item lists of this package home is
the item at seq 0, so the reader puts a home item (NAV_WAYPOINT, frame 0 GLOBAL, AMSL, the
row QGroundControl writes when it exports `.waypoints`) in front of the file's items and the
writer takes it out again. What `.plan` cannot carry is therefore lost on a round trip: the
`current` flag of every item and the frame/params of the home row.

Each mission item is a `SimpleItem`: `command`, `frame`, `params` (7 numbers, NaN as null,
params[4]/[5] the latitude/longitude in degrees, params[6] the altitude), `autoContinue`,
`doJumpId` (= the item's seq, which DO_JUMP targets refer to), and for position frames
`AltitudeMode` (1 relative, 2 absolute, 4 terrain frame), `Altitude` and `AMSLAltAboveTerrain`.
The reader trusts `frame` and `params`, not the display fields. ComplexItems (surveys, corridor
scans) are refused with a clear error: they are not lists of mission items until QGroundControl
expands them. `geoFence` and `rallyPoints` are kept as they were read, after checking that
they parse (`qgc_fence`: circles, polygons of >= 3 vertices, rally points whose altitude fits
an int16); `PlanFile.fence()` and `PlanFile.rally()` give them as fence and rally lists.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from mission.formats.errors import PlanFormatError
from mission.formats.item_checks import item_problem
from mission.formats.qgc_fence import geofence_from_json, geofence_json, rally_from_json, rally_json
from mission.formats.waypoints import format_float
from mission.geofence import GeoFence, RallyPoint
from mission.items import INT32_MAX, INT32_MIN, Command, Frame, MissionItem, deg_to_e7, e7_to_deg

FIRMWARE_ARDUPILOT = 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
FIRMWARE_PX4 = 12  # MAV_AUTOPILOT_PX4
VEHICLE_FIXED_WING = 1  # MAV_TYPE_FIXED_WING
VEHICLE_QUADROTOR = 2  # MAV_TYPE_QUADROTOR
GROUND_STATION = "gcs-planner"

ALTITUDE_MODE_RELATIVE = 1
ALTITUDE_MODE_ABSOLUTE = 2
ALTITUDE_MODE_TERRAIN_FRAME = 4
_ALTITUDE_MODES: dict[int, int] = {
    Frame.GLOBAL: ALTITUDE_MODE_ABSOLUTE,
    Frame.GLOBAL_INT: ALTITUDE_MODE_ABSOLUTE,
    Frame.GLOBAL_RELATIVE_ALT: ALTITUDE_MODE_RELATIVE,
    Frame.GLOBAL_RELATIVE_ALT_INT: ALTITUDE_MODE_RELATIVE,
    Frame.GLOBAL_TERRAIN_ALT: ALTITUDE_MODE_TERRAIN_FRAME,
    Frame.GLOBAL_TERRAIN_ALT_INT: ALTITUDE_MODE_TERRAIN_FRAME,
}
_PARAM_INDEX = {"x": 4, "y": 5}  # where a .plan item holds the latitude and longitude


def _empty_geofence() -> dict[str, Any]:
    return {"circles": [], "polygons": [], "version": 2}


def _empty_rally_points() -> dict[str, Any]:
    return {"points": [], "version": 2}


@dataclass(frozen=True)
class PlanFile:
    """A `.plan` file: `items[0]` is home (from plannedHomePosition), then the mission items."""

    items: list[MissionItem]
    firmware_type: int = FIRMWARE_ARDUPILOT
    vehicle_type: int = VEHICLE_QUADROTOR
    cruise_speed_m_s: float = 15.0
    hover_speed_m_s: float = 5.0
    ground_station: str = GROUND_STATION
    geofence: dict[str, Any] = field(default_factory=_empty_geofence)
    rally_points: dict[str, Any] = field(default_factory=_empty_rally_points)

    def fence(self) -> GeoFence:
        """The `geoFence` section as a fence (PlanFormatError naming the JSON path)."""
        return geofence_from_json(self.geofence)

    def rally(self) -> list[RallyPoint]:
        """The `rallyPoints` section as rally points (PlanFormatError naming the JSON path)."""
        return rally_from_json(self.rally_points)


def write_plan(
    items: Sequence[MissionItem],
    *,
    firmware_type: int = FIRMWARE_ARDUPILOT,
    vehicle_type: int = VEHICLE_QUADROTOR,
    cruise_speed_m_s: float = 15.0,
    hover_speed_m_s: float = 5.0,
    geofence: GeoFence | None = None,
    rally: Sequence[RallyPoint] = (),
) -> str:
    """Write items (home first) as `.plan` JSON text, with the geofence and rally points
    (empty sections without them)."""
    plan = PlanFile(
        items=list(items),
        firmware_type=firmware_type,
        vehicle_type=vehicle_type,
        cruise_speed_m_s=cruise_speed_m_s,
        hover_speed_m_s=hover_speed_m_s,
        geofence=_empty_geofence() if geofence is None else geofence_json(geofence),
        rally_points=rally_json(rally),
    )
    return dump_plan(plan)


def dump_plan(plan: PlanFile) -> str:
    """Write a `PlanFile` as `.plan` JSON text (sorted keys, 4-space indent, as QGC writes)."""
    if not plan.items:
        raise ValueError("a .plan needs the home item (seq 0) for plannedHomePosition")
    home, mission_items = plan.items[0], plan.items[1:]
    document = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": plan.ground_station,
        "mission": {
            "version": 2,
            "firmwareType": plan.firmware_type,
            "vehicleType": plan.vehicle_type,
            "cruiseSpeed": _finite(plan.cruise_speed_m_s, "cruise speed"),
            "hoverSpeed": _finite(plan.hover_speed_m_s, "hover speed"),
            "plannedHomePosition": [
                e7_to_deg(home.x),
                e7_to_deg(home.y),
                _finite(home.z, "home altitude"),
            ],
            "items": [_item_json(item, seq) for seq, item in enumerate(mission_items, start=1)],
        },
        "geoFence": plan.geofence,
        "rallyPoints": plan.rally_points,
    }
    return json.dumps(document, indent=4, sort_keys=True, allow_nan=False) + "\n"


def read_plan(text: str) -> PlanFile:
    """Parse `.plan` JSON text; items are numbered from 0 with home at seq 0."""
    try:
        document = json.loads(text.removeprefix("\ufeff"))
    except json.JSONDecodeError as exc:
        raise PlanFormatError(
            f"line {exc.lineno}, column {exc.colno}", f"not valid JSON: {exc.msg}"
        ) from exc
    top = _object(document, "file")
    if top.get("fileType") != "Plan":
        raise PlanFormatError("fileType", f"expected 'Plan', found {top.get('fileType')!r}")
    if top.get("version") != 1:
        raise PlanFormatError("version", f"expected 1, found {top.get('version')!r}")
    mission = _object(top.get("mission"), "mission")
    if mission.get("version") != 2:
        raise PlanFormatError("mission.version", f"expected 2, found {mission.get('version')!r}")
    raw_items = mission.get("items")
    if not isinstance(raw_items, list):
        raise PlanFormatError("mission.items", "expected a list of items")
    items = [_home_item(mission.get("plannedHomePosition"))]
    for index, raw in enumerate(raw_items):
        items.append(_parse_item(raw, f"mission.items[{index}]", seq=index + 1))
    plan = PlanFile(
        items=items,
        firmware_type=_optional_int(mission, "firmwareType", FIRMWARE_ARDUPILOT),
        vehicle_type=_optional_int(mission, "vehicleType", VEHICLE_QUADROTOR),
        cruise_speed_m_s=_optional_number(mission, "cruiseSpeed", 15.0),
        hover_speed_m_s=_optional_number(mission, "hoverSpeed", 5.0),
        ground_station=str(top.get("groundStation", "")),
        geofence=_object(top.get("geoFence", _empty_geofence()), "geoFence"),
        rally_points=_object(top.get("rallyPoints", _empty_rally_points()), "rallyPoints"),
    )
    plan.fence()  # refuse sections QGroundControl or a vehicle would refuse
    plan.rally()
    return plan


def _item_json(item: MissionItem, seq: int) -> dict[str, Any]:
    params = [item.param1, item.param2, item.param3, item.param4]
    entry: dict[str, Any] = {
        "type": "SimpleItem",
        "command": int(item.command),
        "frame": int(item.frame),
        "params": [
            *(None if math.isnan(p) else _finite(p, f"item {seq} param") for p in params),
            e7_to_deg(item.x),
            e7_to_deg(item.y),
            _finite(item.z, f"item {seq} altitude"),
        ],
        "autoContinue": bool(item.autocontinue),
        "doJumpId": seq,
    }
    mode = _ALTITUDE_MODES.get(int(item.frame))
    if mode is not None:
        entry["AltitudeMode"] = mode
        entry["Altitude"] = _finite(item.z, f"item {seq} altitude")
        entry["AMSLAltAboveTerrain"] = None
    return entry


def _home_item(raw: Any) -> MissionItem:
    where = "mission.plannedHomePosition"
    if not isinstance(raw, list) or len(raw) != 3:
        raise PlanFormatError(where, "expected [latitude, longitude, AMSL altitude]")
    lat, lon, alt = (_number(value, f"{where}[{i}]") for i, value in enumerate(raw))
    x, y = _e7(lat, f"{where}[0]"), _e7(lon, f"{where}[1]")
    if not -90.0 <= lat <= 90.0:
        raise PlanFormatError(f"{where}[0]", f"latitude {lat} deg is outside -90..90")
    if not -180.0 <= lon <= 180.0:
        raise PlanFormatError(f"{where}[1]", f"longitude {lon} deg is outside -180..180")
    try:
        return MissionItem(seq=0, frame=Frame.GLOBAL, command=Command.NAV_WAYPOINT, x=x, y=y, z=alt)
    except ValueError as exc:
        raise PlanFormatError(f"{where}[2]", str(exc)) from None


def _parse_item(raw: Any, where: str, seq: int) -> MissionItem:
    entry = _object(raw, where)
    kind = entry.get("type")
    if kind == "ComplexItem":
        pattern = entry.get("complexItemType", "complex")
        raise PlanFormatError(
            where,
            f"a {pattern} ComplexItem is not supported: only SimpleItems are mission items",
        )
    if kind != "SimpleItem":
        raise PlanFormatError(f"{where}.type", f"expected 'SimpleItem', found {kind!r}")
    params = entry.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise PlanFormatError(f"{where}.params", "expected a list of 7 numbers (or null)")
    values = [
        math.nan if value is None else _number(value, f"{where}.params[{i}]")
        for i, value in enumerate(params)
    ]
    for i in (4, 5, 6):
        if math.isnan(values[i]):
            raise PlanFormatError(f"{where}.params[{i}]", "latitude/longitude/altitude is null")
    auto_continue = entry.get("autoContinue", True)
    if not isinstance(auto_continue, bool):
        raise PlanFormatError(f"{where}.autoContinue", "expected true or false")
    try:
        item = _simple_item(entry, where, seq, values, auto_continue)
    except ValueError as exc:  # a value MISSION_ITEM_INT cannot carry (float32 overflow)
        if isinstance(exc, PlanFormatError):
            raise
        raise PlanFormatError(where, str(exc)) from None
    problem = item_problem(item.frame, item.command, item.x, item.y)
    if problem is not None:
        field, reason = problem
        index = _PARAM_INDEX.get(field)
        raise PlanFormatError(f"{where}.{field if index is None else f'params[{index}]'}", reason)
    return item


def _simple_item(
    entry: dict[str, Any], where: str, seq: int, values: list[float], auto_continue: bool
) -> MissionItem:
    return MissionItem(
        seq=seq,
        frame=_int(entry.get("frame"), f"{where}.frame", 0xFF),
        command=_int(entry.get("command"), f"{where}.command", 0xFFFF),
        autocontinue=int(auto_continue),
        param1=values[0],
        param2=values[1],
        param3=values[2],
        param4=values[3],
        x=_e7(values[4], f"{where}.params[4]"),
        y=_e7(values[5], f"{where}.params[5]"),
        z=values[6],
    )


def _object(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise PlanFormatError(where, "expected a JSON object")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise PlanFormatError(where, f"expected a number, found {value!r}")
    if not math.isfinite(value):
        raise PlanFormatError(where, f"{value} is not a finite number")
    return float(value)


def _int(value: Any, where: str, top: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise PlanFormatError(where, f"expected an integer, found {value!r}")
    if not 0 <= value <= top:
        raise PlanFormatError(where, f"{value} is outside 0..{top}")
    return value


def _optional_int(mission: dict[str, Any], key: str, default: int) -> int:
    return default if key not in mission else _int(mission[key], f"mission.{key}", 0xFF)


def _optional_number(mission: dict[str, Any], key: str, default: float) -> float:
    return default if key not in mission else _number(mission[key], f"mission.{key}")


def _e7(degrees: float, where: str) -> int:
    value = round(degrees * 1e7) if math.isfinite(degrees) else None
    if value is None or not INT32_MIN <= value <= INT32_MAX:
        raise PlanFormatError(where, f"{degrees} deg does not fit int32 degE7")
    return deg_to_e7(degrees)


def _finite(value: float, what: str) -> float:
    """A finite value as the float64 of its shortest text (JSON then shows "558.986")."""
    if not math.isfinite(value):
        raise ValueError(f"{what} {value} cannot be written to a .plan file")
    return float(format_float(value))
