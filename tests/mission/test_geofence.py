"""Fence and rally items: built, parsed back, and refused where an autopilot would refuse."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.geofence import (
    FenceCircle,
    FenceError,
    FencePolygon,
    GeoFence,
    RallyPoint,
    fence_from_items,
    fence_items,
    rally_from_items,
    rally_items,
)
from mission.items import MissionType

lat = st.floats(-89.0, 89.0).map(lambda v: round(v, 7))
lon = st.floats(-179.0, 179.0).map(lambda v: round(v, 7))


@given(
    st.lists(st.lists(st.tuples(lat, lon), min_size=3, max_size=8), max_size=3),
    st.lists(st.tuples(lat, lon, st.integers(1, 5000)), max_size=4),
)
def test_fence_items_round_trip(
    polygons: list[list[tuple[float, float]]], circles: list[tuple[float, float, int]]
) -> None:
    fence = GeoFence(
        polygons=tuple(FencePolygon(tuple(p)) for p in polygons),
        circles=tuple(FenceCircle(a, b, float(r)) for a, b, r in circles),
    )
    items = fence_items(fence)
    assert all(i.mission_type == MissionType.FENCE for i in items)
    assert [i.seq for i in items] == list(range(len(items)))
    back = fence_from_items(items)
    assert len(back.polygons) == len(polygons) and len(back.circles) == len(circles)
    for got, want in zip(back.polygons, polygons, strict=True):
        assert got.inclusion
        for (glat, glon), (wlat, wlon) in zip(got.vertices_deg, want, strict=True):
            assert abs(glat - wlat) < 1e-7 and abs(glon - wlon) < 1e-7
    assert [c.radius_m for c in back.circles] == [float(r) for _, _, r in circles]
    assert not any(c.inclusion for c in back.circles)


def test_rally_round_trip_and_int16_limit() -> None:
    items = rally_items([RallyPoint(-35.0, 149.0, 80.0)])
    assert items[0].command == 5100 and items[0].frame == 6
    assert items[0].mission_type == MissionType.RALLY
    assert rally_from_items(items) == [RallyPoint(-35.0, 149.0, 80.0)]
    with pytest.raises(FenceError, match="int16"):
        rally_items([RallyPoint(-35.0, 149.0, 40000.0)])


def test_refusals_name_the_field() -> None:
    with pytest.raises(FenceError, match=r"polygons\[0\].*3 vertices"):
        fence_items(GeoFence(polygons=(FencePolygon(((0.0, 0.0), (0.0, 1.0))),)))
    with pytest.raises(FenceError, match=r"circles\[0\].radius_m"):
        fence_items(GeoFence(circles=(FenceCircle(0.0, 0.0, 0.0),)))
    good = fence_items(GeoFence(polygons=(FencePolygon(((0.0, 0.0), (0.0, 1.0), (1.0, 1.0))),)))
    with pytest.raises(FenceError, match="not 3 items alike"):
        fence_from_items(good[:2])
    two = [dataclasses.replace(i, param1=2.0) for i in good[:2]]
    with pytest.raises(FenceError, match=r"items\[0\].param1"):
        fence_from_items(two)
    with pytest.raises(FenceError, match="not a fence command"):
        fence_from_items([dataclasses.replace(good[0], command=16)])


def test_items_outside_the_frames_an_autopilot_takes_are_refused() -> None:
    fence = fence_items(GeoFence(circles=(FenceCircle(1.0, 2.0, 50.0),)))
    with pytest.raises(FenceError, match=r"items\[0\].frame") as caught:
        fence_from_items([dataclasses.replace(fence[0], frame=1)])  # MAV_FRAME_LOCAL_NED
    assert caught.value.index == 0
    polygon = fence_items(GeoFence(polygons=(FencePolygon(((0.0, 0.0), (0.0, 1.0), (1.0, 1.0))),)))
    local_vertex = [*polygon[:2], dataclasses.replace(polygon[2], frame=1)]
    with pytest.raises(FenceError, match=r"items\[2\].frame") as caught:
        fence_from_items(local_vertex)
    assert caught.value.index == 2
    rally = rally_items([RallyPoint(1.0, 2.0, 30.0), RallyPoint(1.0, 2.0, 40.0)])
    with pytest.raises(FenceError, match=r"items\[1\].frame.*relative") as caught:
        rally_from_items([rally[0], dataclasses.replace(rally[1], frame=0)])  # AMSL
    assert caught.value.index == 1
    assert rally_from_items([dataclasses.replace(rally[0], frame=3)])[0].alt_rel_m == 30.0


def test_parse_errors_carry_the_item_index() -> None:
    good = fence_items(
        GeoFence(
            polygons=(FencePolygon(((0.0, 0.0), (0.0, 1.0), (1.0, 1.0))),),
            circles=(FenceCircle(1.0, 2.0, 50.0),),
        )
    )
    with pytest.raises(FenceError) as caught:
        fence_from_items([*good[:3], dataclasses.replace(good[3], param1=0.0)])
    assert caught.value.index == 3 and caught.value.field == "items[3].param1"
    rally = rally_items([RallyPoint(1.0, 2.0, 30.0)])
    with pytest.raises(FenceError) as caught:
        rally_from_items([rally[0], dataclasses.replace(rally[0], z=40000.0)])
    assert caught.value.index == 1 and "int16" in caught.value.reason
