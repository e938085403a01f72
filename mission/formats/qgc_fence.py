"""QGroundControl's `geoFence` and `rallyPoints` sections of a `.plan` file <-> fence and rally.

`geoFence`: `{"version": 2, "circles": [...], "polygons": [...]}`; a circle is
`{"version": 1, "inclusion": false, "circle": {"center": [lat, lon], "radius": m}}`, a polygon
`{"version": 1, "inclusion": true, "polygon": [[lat, lon], ...]}`. `rallyPoints`:
`{"version": 2, "points": [[lat, lon, alt_rel_m], ...]}` (QGC's GeoFenceController.cc,
QGCFenceCircle.cc, QGCFencePolygon.cc, RallyPointController.cc). Errors name the JSON path.
Radii and altitudes that came from items (float32 on the wire) are written as the shortest text
of their float32 ("44.52", not "44.52000045776367"), as the `.waypoints` writer does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from mission.formats.errors import PlanFormatError
from mission.formats.waypoints import format_float
from mission.geofence import (
    FenceCircle,
    FenceError,
    FencePolygon,
    GeoFence,
    RallyPoint,
    rally_items,
)


def geofence_json(fence: GeoFence) -> dict[str, Any]:
    return {
        "version": 2,
        "circles": [
            {
                "version": 1,
                "inclusion": c.inclusion,
                "circle": {"center": [c.lat_deg, c.lon_deg], "radius": _shortest(c.radius_m)},
            }
            for c in fence.circles
        ],
        "polygons": [
            {"version": 1, "inclusion": p.inclusion, "polygon": [list(v) for v in p.vertices_deg]}
            for p in fence.polygons
        ],
    }


def rally_json(points: Sequence[RallyPoint]) -> dict[str, Any]:
    return {
        "version": 2,
        "points": [[p.lat_deg, p.lon_deg, _shortest(p.alt_rel_m)] for p in points],
    }


def _shortest(value: float) -> float:
    return float(format_float(value, allow_nan=False))


def geofence_from_json(section: dict[str, Any]) -> GeoFence:
    circles = []
    for i, raw in enumerate(_list(section.get("circles", []), "geoFence.circles")):
        where = f"geoFence.circles[{i}]"
        circle = _dict(_dict(raw, where).get("circle"), f"{where}.circle")
        center = _list(circle.get("center"), f"{where}.circle.center")
        if len(center) != 2:
            raise PlanFormatError(f"{where}.circle.center", "needs [lat, lon]")
        lat, lon = _lat_lon(center, f"{where}.circle.center")
        radius = _number(circle.get("radius"), f"{where}.circle.radius")
        if radius <= 0:
            raise PlanFormatError(f"{where}.circle.radius", f"must be positive, got {radius}")
        circles.append(FenceCircle(lat, lon, radius, bool(raw.get("inclusion", False))))
    polygons = []
    for i, raw in enumerate(_list(section.get("polygons", []), "geoFence.polygons")):
        where = f"geoFence.polygons[{i}]"
        vertices = _list(_dict(raw, where).get("polygon"), f"{where}.polygon")
        if len(vertices) < 3:
            raise PlanFormatError(f"{where}.polygon", f"needs >= 3 vertices, got {len(vertices)}")
        points = tuple(
            _lat_lon(_list(v, f"{where}.polygon[{j}]"), f"{where}.polygon[{j}]")
            for j, v in enumerate(vertices)
        )
        polygons.append(FencePolygon(points, bool(raw.get("inclusion", True))))
    return GeoFence(tuple(polygons), tuple(circles))


def rally_from_json(section: dict[str, Any]) -> list[RallyPoint]:
    points = []
    for i, raw in enumerate(_list(section.get("points", []), "rallyPoints.points")):
        where = f"rallyPoints.points[{i}]"
        values = _list(raw, where)
        if len(values) != 3:
            raise PlanFormatError(where, "needs [lat, lon, alt]")
        lat, lon = _lat_lon(values[:2], where)
        point = RallyPoint(lat, lon, _number(values[2], f"{where}[2]"))
        try:
            rally_items([point])
        except FenceError as exc:
            raise PlanFormatError(where, f"{exc.reason}") from None
        points.append(point)
    return points


def _lat_lon(values: list[Any], where: str) -> tuple[float, float]:
    lat, lon = _number(values[0], f"{where}[0]"), _number(values[1], f"{where}[1]")
    if not -90.0 <= lat <= 90.0:
        raise PlanFormatError(f"{where}[0]", f"latitude {lat} is outside -90..90")
    if not -180.0 <= lon <= 180.0:
        raise PlanFormatError(f"{where}[1]", f"longitude {lon} is outside -180..180")
    return lat, lon


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PlanFormatError(where, f"needs a finite number, got {value!r}")
    return float(value)


def _list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise PlanFormatError(where, "needs a list")
    return value


def _dict(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise PlanFormatError(where, "needs an object")
    return value
