"""GeoJSON and KML exports: structure, exact positions, AMSL altitudes per frame."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.formats.geojson import path_geojson
from mission.formats.kml import path_kml
from mission.formats.map_points import map_points
from mission.items import Frame, MissionItem, renumber

KML_NS = {"k": "http://www.opengis.net/kml/2.2"}
PATH = np.array([[-35.0, 149.0, 600.0], [-35.001, 149.002, 640.0], [-35.002, 149.003, 650.0]])


def _items() -> list[MissionItem]:
    return renumber(
        [
            MissionItem.home(-35.0, 149.0, 580.0),
            MissionItem.takeoff(-35.0, 149.0, 20.0, Frame.GLOBAL_RELATIVE_ALT_INT),
            MissionItem.change_speed(10.0),
            MissionItem.waypoint(-35.001, 149.002, 60.0, Frame.GLOBAL_RELATIVE_ALT_INT, 4.0),
            MissionItem.waypoint(-35.0015, 149.0025, 50.0, Frame.GLOBAL_TERRAIN_ALT_INT),
            MissionItem.waypoint(-35.002, 149.003, 650.0, Frame.GLOBAL_INT),
            MissionItem.return_to_launch(Frame.GLOBAL_RELATIVE_ALT_INT),
        ]
    )


def test_map_points_altitudes_per_frame() -> None:
    points = map_points(_items(), 580.0, lambda lat, lon: 590.0)
    assert [p.properties["seq"] for p in points] == [0, 1, 3, 4, 5]  # no speed, no RTL
    assert [p.alt_amsl_m for p in points] == [580.0, 600.0, 640.0, 640.0, 650.0]
    assert points[2].properties["acceptance_radius_m"] == 4.0
    assert points[0].properties["name"] == "home"
    without_ground = map_points(_items(), 580.0)
    assert without_ground[3].alt_amsl_m is None


def test_geojson_structure() -> None:
    points = map_points(_items(), 580.0)
    collection = json.loads(path_geojson(PATH, points, name="demo"))
    assert collection["type"] == "FeatureCollection" and collection["name"] == "demo"
    line, *features = collection["features"]
    assert line["geometry"]["coordinates"][1] == [149.002, -35.001, 640.0]  # lon, lat, alt
    assert [f["geometry"]["type"] for f in features] == ["Point"] * 5
    assert features[3]["geometry"]["coordinates"] == [149.0025, -35.0015]  # no AMSL: 2-D
    assert features[3]["properties"]["alt_amsl_m"] is None
    assert features[1]["properties"]["command_name"] == "TAKEOFF"


def test_kml_structure_and_escaping() -> None:
    root = ET.fromstring(path_kml(PATH, map_points(_items(), 580.0), name="a < b & c"))
    assert root.find("k:Document/k:name", KML_NS).text == "a < b & c"  # type: ignore[union-attr]
    marks = root.findall(".//k:Placemark", KML_NS)
    assert len(marks) == 6
    coordinates = marks[0].find(".//k:coordinates", KML_NS).text  # type: ignore[union-attr]
    assert coordinates.split()[0] == "149.00000000,-35.00000000,600.000"  # type: ignore[union-attr]
    modes = [m.find(".//k:altitudeMode", KML_NS).text for m in marks[1:]]  # type: ignore[union-attr]
    assert modes == ["absolute", "absolute", "absolute", "clampToGround", "absolute"]


@pytest.mark.parametrize("bad", [PATH[:1], PATH[:, :2], np.full((2, 3), math.nan)])
def test_bad_paths_are_refused(bad: np.ndarray) -> None:
    with pytest.raises(ValueError, match="path_lla"):
        path_geojson(bad, [])
    with pytest.raises(ValueError, match="path_lla"):
        path_kml(bad, [])


@settings(max_examples=100, deadline=None)
@given(
    st.integers(-900_000_000, 900_000_000),
    st.integers(-1_800_000_000, 1_800_000_000),
    st.floats(-100.0, 5000.0),
)
def test_point_positions_are_the_item_integers(lat_e7: int, lon_e7: int, alt_m: float) -> None:
    item = MissionItem(seq=0, frame=Frame.GLOBAL_INT, command=16, x=lat_e7, y=lon_e7, z=alt_m)
    if lat_e7 == 0 and lon_e7 == 0:
        return
    points = map_points([item], alt_m)
    feature = json.loads(path_geojson(PATH, points))["features"][1]
    lon, lat, alt = feature["geometry"]["coordinates"]
    assert (round(lat * 1e7), round(lon * 1e7)) == (lat_e7, lon_e7)
    assert alt == pytest.approx(item.z, abs=5.1e-4)  # to 1 mm
    root = ET.fromstring(path_kml(PATH, points))
    text = root.findall(".//k:Placemark", KML_NS)[1].find(".//k:coordinates", KML_NS).text  # type: ignore[union-attr]
    klon, klat, _kalt = (float(v) for v in text.split(","))  # type: ignore[union-attr]
    assert (round(klat * 1e7), round(klon * 1e7)) == (lat_e7, lon_e7)
