"""QGroundControl's geoFence / rallyPoints sections <-> fence and rally."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.formats.errors import PlanFormatError
from mission.formats.qgc_fence import geofence_from_json, geofence_json, rally_from_json, rally_json
from mission.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint

lat = st.floats(-90.0, 90.0)
lon = st.floats(-180.0, 180.0)


@given(
    st.lists(st.lists(st.tuples(lat, lon), min_size=3, max_size=6), max_size=3),
    st.lists(st.tuples(lat, lon, st.floats(0.1, 1e5), st.booleans()), max_size=3),
    st.lists(st.tuples(lat, lon, st.floats(-1000, 10000)), max_size=3),
)
def test_sections_round_trip(
    polygons: list[list[tuple[float, float]]],
    circles: list[tuple[float, float, float, bool]],
    rally: list[tuple[float, float, float]],
) -> None:
    fence = GeoFence(
        tuple(FencePolygon(tuple(p)) for p in polygons),
        tuple(FenceCircle(a, b, r, inc) for a, b, r, inc in circles),
    )
    back = geofence_from_json(geofence_json(fence))
    assert back.polygons == fence.polygons
    # Radii and altitudes are float32 on the wire: written as the float32's shortest text.
    assert [(c.lat_deg, c.lon_deg, c.inclusion) for c in back.circles] == [
        (c.lat_deg, c.lon_deg, c.inclusion) for c in fence.circles
    ]
    assert [np.float32(c.radius_m) for c in back.circles] == [
        np.float32(c.radius_m) for c in fence.circles
    ]
    points = [RallyPoint(*p) for p in rally]
    got = rally_from_json(rally_json(points))
    assert [(p.lat_deg, p.lon_deg) for p in got] == [(p.lat_deg, p.lon_deg) for p in points]
    assert [np.float32(p.alt_rel_m) for p in got] == [np.float32(p.alt_rel_m) for p in points]
    assert rally_json(got) == rally_json(points)  # writing is stable


def test_float32_values_are_written_as_their_shortest_text() -> None:
    from mission.geofence import rally_from_items, rally_items

    points = rally_from_items(rally_items([RallyPoint(1.0, 2.0, 44.52)]))
    assert points[0].alt_rel_m != 44.52  # float32 on the wire
    assert rally_json(points)["points"] == [[1.0, 2.0, 44.52]]
    circle = FenceCircle(1.0, 2.0, float(np.float32(12.3)))
    assert geofence_json(GeoFence(circles=(circle,)))["circles"][0]["circle"]["radius"] == 12.3


def test_qgc_field_names() -> None:
    section = geofence_json(GeoFence(circles=(FenceCircle(1.0, 2.0, 30.0),)))
    assert section == {
        "version": 2,
        "circles": [
            {"version": 1, "inclusion": False, "circle": {"center": [1.0, 2.0], "radius": 30.0}}
        ],
        "polygons": [],
    }


@pytest.mark.parametrize(
    ("section", "where"),
    [
        ({"polygons": [{"polygon": [[0, 0], [0, 1]]}]}, r"geoFence.polygons\[0\].polygon"),
        ({"circles": [{"circle": {"center": [0, 0], "radius": 0}}]}, "circle.radius"),
        ({"circles": [{"circle": {"center": [95, 0], "radius": 5}}]}, r"center\[0\]"),
    ],
)
def test_bad_fence_sections_name_the_path(section: dict[str, Any], where: str) -> None:
    with pytest.raises(PlanFormatError, match=where):
        geofence_from_json(section)


def test_rally_altitude_outside_int16_is_refused() -> None:
    with pytest.raises(PlanFormatError, match="int16"):
        rally_from_json({"points": [[0.0, 0.0, 40000.0]]})
