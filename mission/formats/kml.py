"""KML export (Google Earth): the planned path and the mission's points at AMSL altitudes.

`altitudeMode` is `absolute` (above sea level) for everything with a known AMSL altitude; a
point without one (terrain frame with no ground model) is clamped to the ground. KML's
`relativeToGround` is not used: relative-frame altitudes are above home, not above the ground.
"""

from __future__ import annotations

from collections.abc import Sequence
from xml.sax.saxutils import escape

from numpy.typing import ArrayLike

from mission.formats.map_points import MapPoint, validated_path_lla

_HEADER = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2">
<Document>
<name>{name}</name>
<Style id="path"><LineStyle><color>ff0000ff</color><width>3</width></LineStyle></Style>
<Style id="item"><IconStyle><scale>0.8</scale></IconStyle></Style>
"""


def path_kml(
    path_lla: ArrayLike, points: Sequence[MapPoint], name: str = "gcs-planner mission"
) -> str:
    """KML text: path `(M, 3)` `[lat_deg, lon_deg, alt_amsl_m]` as a LineString + Placemarks."""
    path = validated_path_lla(path_lla)
    coordinates = " ".join(f"{lon:.8f},{lat:.8f},{alt:.3f}" for lat, lon, alt in path)
    parts = [
        _HEADER.format(name=escape(name)),
        "<Placemark><name>planned path</name><styleUrl>#path</styleUrl>\n"
        "<LineString><altitudeMode>absolute</altitudeMode>"
        f"<coordinates>{coordinates}</coordinates></LineString></Placemark>\n",
    ]
    for point in points:
        props = point.properties
        description = "; ".join(f"{key}={value}" for key, value in props.items() if key != "name")
        if point.alt_amsl_m is None:
            mode, where = "clampToGround", f"{point.lon_deg:.7f},{point.lat_deg:.7f},0"
        else:
            mode = "absolute"
            where = f"{point.lon_deg:.7f},{point.lat_deg:.7f},{point.alt_amsl_m:.3f}"
        parts.append(
            f"<Placemark><name>{escape(str(props.get('name', '')))}</name>"
            f"<description>{escape(description)}</description><styleUrl>#item</styleUrl>"
            f"<Point><altitudeMode>{mode}</altitudeMode>"
            f"<coordinates>{where}</coordinates></Point></Placemark>\n"
        )
    parts.append("</Document>\n</kml>\n")
    return "".join(parts)
