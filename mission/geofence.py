"""Geofence and rally points as MAVLink items (`mission_type` FENCE and RALLY), and back.

Fence items (MAVLink common): 5001 inclusion polygon vertex (param1 = the polygon's vertex
count; consecutive vertices form one polygon), 5002 the exclusion twin, 5003/5004 inclusion /
exclusion circle (param1 = radius in metres), in `GLOBAL_INT` as MAVSDK's Geofence plugin sends
them. Rally points are 5100 in `GLOBAL_RELATIVE_ALT_INT` (the only frames ArduPilot accepts), with
an altitude that fits an int16. Parsing refuses what an autopilot would: a polygon of fewer than
3 vertices, vertex counts that disagree, a circle radius that is not positive, a fence item
outside the global frames, a rally point outside the relative-altitude frames or with an
altitude outside the int16 range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from mission.items import Frame, MissionItem, MissionType, deg_to_e7, renumber

POLYGON_INCLUSION = 5001
POLYGON_EXCLUSION = 5002
CIRCLE_INCLUSION = 5003
CIRCLE_EXCLUSION = 5004
RETURN_POINT = 5000
RALLY_POINT = 5100
FENCE_COMMANDS = frozenset(
    {RETURN_POINT, POLYGON_INCLUSION, POLYGON_EXCLUSION, CIRCLE_INCLUSION, CIRCLE_EXCLUSION}
)
INT16_MIN, INT16_MAX = -(2**15), 2**15 - 1
# ArduPilot's fence takes global, relative and terrain frames (the altitude is ignored).
FENCE_FRAMES = frozenset(
    {
        Frame.GLOBAL,
        Frame.GLOBAL_RELATIVE_ALT,
        Frame.GLOBAL_INT,
        Frame.GLOBAL_RELATIVE_ALT_INT,
        Frame.GLOBAL_TERRAIN_ALT,
        Frame.GLOBAL_TERRAIN_ALT_INT,
    }
)
RALLY_FRAMES = frozenset({Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT})


class FenceError(ValueError):
    """A fence or rally list an autopilot would refuse; `field` names the item and field,
    `index` is the item's position in the list parsed (None when building items)."""

    def __init__(self, field: str, reason: str, index: int | None = None) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
        self.index = index


@dataclass(frozen=True)
class FencePolygon:
    vertices_deg: tuple[tuple[float, float], ...]  # (lat_deg, lon_deg)
    inclusion: bool = True


@dataclass(frozen=True)
class FenceCircle:
    lat_deg: float
    lon_deg: float
    radius_m: float
    inclusion: bool = False


@dataclass(frozen=True)
class GeoFence:
    polygons: tuple[FencePolygon, ...] = ()
    circles: tuple[FenceCircle, ...] = ()

    @property
    def empty(self) -> bool:
        return not self.polygons and not self.circles


@dataclass(frozen=True)
class RallyPoint:
    lat_deg: float
    lon_deg: float
    alt_rel_m: float  # above home


def fence_items(fence: GeoFence) -> list[MissionItem]:
    """Polygons first, then circles (MAVSDK's order), numbered from 0."""
    items: list[MissionItem] = []
    for p, polygon in enumerate(fence.polygons):
        _check_polygon(f"polygons[{p}]", polygon)
        command = POLYGON_INCLUSION if polygon.inclusion else POLYGON_EXCLUSION
        count = float(len(polygon.vertices_deg))
        for lat, lon in polygon.vertices_deg:
            items.append(_positioned(command, lat, lon, count, Frame.GLOBAL_INT, 0.0))
    for c, circle in enumerate(fence.circles):
        _check_radius(f"circles[{c}].radius_m", circle.radius_m)
        command = CIRCLE_INCLUSION if circle.inclusion else CIRCLE_EXCLUSION
        items.append(
            _positioned(command, circle.lat_deg, circle.lon_deg, circle.radius_m, Frame.GLOBAL_INT)
        )
    return renumber(items)


def rally_items(points: Sequence[RallyPoint]) -> list[MissionItem]:
    items = []
    for i, point in enumerate(points):
        _check_rally_alt(f"rally[{i}].alt_rel_m", point.alt_rel_m)
        items.append(
            MissionItem(
                seq=0,
                frame=Frame.GLOBAL_RELATIVE_ALT_INT,
                command=RALLY_POINT,
                x=deg_to_e7(point.lat_deg),
                y=deg_to_e7(point.lon_deg),
                z=point.alt_rel_m,
                mission_type=MissionType.RALLY,
            )
        )
    return renumber(items)


def fence_from_items(items: Sequence[MissionItem]) -> GeoFence:
    """The fence an item list describes; FenceError names `items[seq]` and the field."""
    polygons: list[FencePolygon] = []
    circles: list[FenceCircle] = []
    index = 0
    while index < len(items):
        item = items[index]
        where = f"items[{index}]"
        if item.command in FENCE_COMMANDS and item.frame not in FENCE_FRAMES:
            raise FenceError(
                f"{where}.frame", f"frame {item.frame} is not a global frame", index=index
            )
        if item.command in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
            count = item.param1
            if not (math.isfinite(count) and count == int(count) and count >= 3):
                raise FenceError(
                    f"{where}.param1", f"a polygon needs >= 3 vertices, got {count:g}", index=index
                )
            group = items[index : index + int(count)]
            if len(group) < count or any(
                g.command != item.command or g.param1 != count for g in group
            ):
                raise FenceError(
                    where,
                    f"the polygon's {int(count)} vertices are not {int(count)} items alike",
                    index=index,
                )
            bad_frame = [i for i, g in enumerate(group) if g.frame not in FENCE_FRAMES]
            if bad_frame:
                at = index + bad_frame[0]
                raise FenceError(
                    f"items[{at}].frame", f"frame {items[at].frame} is not a global frame", at
                )
            vertices = tuple((g.lat_deg, g.lon_deg) for g in group)
            polygons.append(FencePolygon(vertices, item.command == POLYGON_INCLUSION))
            index += int(count)
            continue
        if item.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            _check_radius(f"{where}.param1", item.param1, index)
            circles.append(
                FenceCircle(
                    item.lat_deg, item.lon_deg, item.param1, item.command == CIRCLE_INCLUSION
                )
            )
        elif item.command != RETURN_POINT:
            raise FenceError(
                f"{where}.command", f"{item.command} is not a fence command", index=index
            )
        index += 1
    return GeoFence(tuple(polygons), tuple(circles))


def rally_from_items(items: Sequence[MissionItem]) -> list[RallyPoint]:
    points = []
    for index, item in enumerate(items):
        if item.command != RALLY_POINT:
            raise FenceError(
                f"items[{index}].command", f"{item.command} is not a rally point", index=index
            )
        if item.frame not in RALLY_FRAMES:
            raise FenceError(
                f"items[{index}].frame",
                f"frame {item.frame} is not a relative-altitude frame (3 or 6), the only ones "
                "ArduPilot accepts for rally points",
                index=index,
            )
        _check_rally_alt(f"items[{index}].z", item.z, index)
        points.append(RallyPoint(item.lat_deg, item.lon_deg, item.z))
    return points


def as_fence_type(items: Sequence[MissionItem], mission_type: int) -> list[MissionItem]:
    """The items with `mission_type` set (files do not carry it)."""
    return [replace(item, mission_type=mission_type) for item in items]


def _positioned(
    command: int, lat: float, lon: float, param1: float, frame: int, z: float = 0.0
) -> MissionItem:
    return MissionItem(
        seq=0,
        frame=frame,
        command=command,
        param1=param1,
        x=deg_to_e7(lat),
        y=deg_to_e7(lon),
        z=z,
        mission_type=MissionType.FENCE,
    )


def _check_polygon(field: str, polygon: FencePolygon) -> None:
    if len(polygon.vertices_deg) < 3:
        raise FenceError(field, f"a polygon needs >= 3 vertices, got {len(polygon.vertices_deg)}")


def _check_radius(field: str, radius_m: float, index: int | None = None) -> None:
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise FenceError(
            field, f"a circle radius must be a positive number of metres: {radius_m:g}", index
        )


def _check_rally_alt(field: str, alt_m: float, index: int | None = None) -> None:
    if not (math.isfinite(alt_m) and INT16_MIN <= alt_m <= INT16_MAX):
        raise FenceError(
            field, f"{alt_m:g} m does not fit the int16 altitude ArduPilot stores", index
        )


__all__ = [
    "FenceCircle",
    "FenceError",
    "FencePolygon",
    "GeoFence",
    "RallyPoint",
    "as_fence_type",
    "fence_from_items",
    "fence_items",
    "rally_from_items",
    "rally_items",
]
