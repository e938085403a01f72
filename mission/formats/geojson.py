"""GeoJSON export (RFC 7946): the planned path as a LineString, the mission's points as Points.

Coordinates are `[lon, lat, alt_amsl_m]` (WGS84 degrees; the altitude is AMSL, which RFC 7946
leaves to the producer, stated in the collection's `alt_reference`). Waypoint positions come
from the items' degE7 integers, so they are exactly what the vehicle gets.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from numpy.typing import ArrayLike

from mission.formats.map_points import MapPoint, validated_path_lla


def path_geojson(
    path_lla: ArrayLike, points: Sequence[MapPoint], name: str = "gcs-planner mission"
) -> str:
    """FeatureCollection text: path `(M, 3)` `[lat_deg, lon_deg, alt_amsl_m]` + waypoints."""
    path = validated_path_lla(path_lla)
    line = {
        "type": "Feature",
        "geometry": {
            "type": "LineString",
            "coordinates": [
                [round(float(lon), 8), round(float(lat), 8), round(float(alt), 3)]
                for lat, lon, alt in path
            ],
        },
        "properties": {"name": "planned path", "kind": "path", "points": len(path)},
    }
    features: list[dict[str, Any]] = [line]
    for point in points:
        coordinates = [point.lon_deg, point.lat_deg]
        if point.alt_amsl_m is not None and math.isfinite(point.alt_amsl_m):
            coordinates.append(round(point.alt_amsl_m, 3))
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": coordinates},
                "properties": {"kind": "mission_item", **_json_safe(point.properties)},
            }
        )
    collection = {
        "type": "FeatureCollection",
        "name": name,
        "alt_reference": "AMSL",
        "features": features,
    }
    return json.dumps(collection, indent=2, allow_nan=False) + "\n"


def _json_safe(properties: dict[str, Any]) -> dict[str, Any]:
    return {
        key: None if isinstance(value, float) and not math.isfinite(value) else value
        for key, value in properties.items()
    }
