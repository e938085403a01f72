"""The geofence stored as mission_type 1 items, and whether a position breaches it. No I/O.

Items (MAVLink common): 5001/5002 inclusion/exclusion polygon vertex (param1 = the polygon's
vertex count; consecutive vertices form one polygon), 5003/5004 inclusion/exclusion circle
(param1 = radius, m), 5000 return point. Areas are vertical prisms without a top. A position
breaches the fence inside any exclusion area, or outside the inclusion areas: outside any one
of them (ArduPilot's default) or outside all of them (`union_of_inclusions`: PX4, and
ArduPilot with FENCE_OPTIONS bit 1). Distances are local metres around the vehicle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mission.items import MissionItem
from mission.mock.kinematics import offset_m
from mission.mock.params import whole

RETURN_POINT = 5000
POLYGON_INCLUSION, POLYGON_EXCLUSION = 5001, 5002
CIRCLE_INCLUSION, CIRCLE_EXCLUSION = 5003, 5004


@dataclass(frozen=True, slots=True)
class FenceCircle:
    lat_deg: float
    lon_deg: float
    radius_m: float
    inclusion: bool


@dataclass(frozen=True, slots=True)
class FencePolygon:
    vertices: tuple[tuple[float, float], ...]  # (lat_deg, lon_deg)
    inclusion: bool


@dataclass(frozen=True, slots=True)
class Fence:
    circles: tuple[FenceCircle, ...] = ()
    polygons: tuple[FencePolygon, ...] = ()
    return_point: tuple[float, float] | None = None

    @property
    def empty(self) -> bool:
        return not self.circles and not self.polygons


def fence_from_items(items: Sequence[MissionItem]) -> Fence:
    """The fence the items describe; incomplete polygons (fewer than 3 vertices) are skipped."""
    circles: list[FenceCircle] = []
    polygons: list[FencePolygon] = []
    return_point: tuple[float, float] | None = None
    index = 0
    while index < len(items):
        item = items[index]
        if item.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION) and item.param1 > 0:
            inclusion = item.command == CIRCLE_INCLUSION
            circles.append(FenceCircle(item.lat_deg, item.lon_deg, float(item.param1), inclusion))
        elif item.command == RETURN_POINT:
            return_point = (item.lat_deg, item.lon_deg)
        elif item.command in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
            count = max(whole(item.param1), 1)
            group = [it for it in items[index : index + count] if it.command == item.command]
            if len(group) == count >= 3:
                vertices = tuple((it.lat_deg, it.lon_deg) for it in group)
                polygons.append(FencePolygon(vertices, item.command == POLYGON_INCLUSION))
            index += count
            continue
        index += 1
    return Fence(tuple(circles), tuple(polygons), return_point)


def _inside_circle(circle: FenceCircle, lat_deg: float, lon_deg: float) -> bool:
    north, east = offset_m(lat_deg, lon_deg, circle.lat_deg, circle.lon_deg)
    return north * north + east * east <= circle.radius_m * circle.radius_m


def _inside_polygon(polygon: FencePolygon, lat_deg: float, lon_deg: float) -> bool:
    """Even-odd rule in the local plane around the position (the position is the origin)."""
    points = [offset_m(lat_deg, lon_deg, lat, lon) for lat, lon in polygon.vertices]
    inside = False
    for (n1, e1), (n2, e2) in zip(points, points[1:] + points[:1], strict=True):
        if (n1 > 0) != (n2 > 0):
            east_at_crossing = e1 + (0.0 - n1) * (e2 - e1) / (n2 - n1)
            if east_at_crossing > 0:
                inside = not inside
    return inside


def breached(fence: Fence, lat_deg: float, lon_deg: float, union_of_inclusions: bool) -> bool:
    """True when the position is where the fence forbids (see the module docstring)."""
    inclusions: list[bool] = []
    for circle in fence.circles:
        inside = _inside_circle(circle, lat_deg, lon_deg)
        if not circle.inclusion and inside:
            return True
        if circle.inclusion:
            inclusions.append(inside)
    for polygon in fence.polygons:
        inside = _inside_polygon(polygon, lat_deg, lon_deg)
        if not polygon.inclusion and inside:
            return True
        if polygon.inclusion:
            inclusions.append(inside)
    if not inclusions:
        return False
    return not any(inclusions) if union_of_inclusions else not all(inclusions)
