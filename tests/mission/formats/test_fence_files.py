"""Fence and rally files: QGC WPL 110 item lists (no home row) and a .plan's sections."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.formats.errors import MissionFormatError, WaypointsFormatError
from mission.formats.fence_files import (
    load_fence_file,
    load_rally_file,
    read_fence_waypoints,
    read_rally_waypoints,
)
from mission.formats.qgc_plan import read_plan, write_plan
from mission.formats.waypoints import write_waypoints
from mission.geofence import (
    FenceCircle,
    FencePolygon,
    GeoFence,
    RallyPoint,
    fence_from_items,
    fence_items,
    rally_from_items,
    rally_items,
)
from mission.items import MissionItem, MissionType

TRIANGLE = FencePolygon(((-35.0, 149.0), (-35.0, 149.01), (-35.01, 149.01)))
FENCE = GeoFence(polygons=(TRIANGLE,), circles=(FenceCircle(-35.005, 149.005, 120.0),))
RALLY = [RallyPoint(-35.002, 149.002, 60.0), RallyPoint(-35.008, 149.008, 75.5)]

lat = st.integers(-890_000_000, 890_000_000).map(lambda e7: e7 / 1e7)
lon = st.integers(-1_790_000_000, 1_790_000_000).map(lambda e7: e7 / 1e7)


@given(
    st.lists(st.lists(st.tuples(lat, lon), min_size=3, max_size=6), max_size=3),
    st.lists(st.tuples(lat, lon, st.integers(1, 100_000)), max_size=3),
    st.lists(st.tuples(lat, lon, st.integers(-32768, 32767)), max_size=4),
)
def test_files_round_trip_with_mission_types(
    polygons: list[list[tuple[float, float]]],
    circles: list[tuple[float, float, int]],
    rally: list[tuple[float, float, int]],
) -> None:
    fence = GeoFence(
        tuple(FencePolygon(tuple(p)) for p in polygons),
        tuple(FenceCircle(a, b, float(r)) for a, b, r in circles),
    )
    items = read_fence_waypoints(write_waypoints(fence_items(fence)))
    assert all(item.mission_type == MissionType.FENCE for item in items)
    assert fence_from_items(items) == fence
    points = [RallyPoint(a, b, float(alt)) for a, b, alt in rally]
    back = read_rally_waypoints(write_waypoints(rally_items(points)))
    assert all(item.mission_type == MissionType.RALLY for item in back)
    assert rally_from_items(back) == points


def _fence_text(change: str) -> str:
    items = fence_items(FENCE)
    if change == "two vertices":
        items = [dataclasses.replace(i, param1=2.0) for i in items[:2]] + items[3:]
    elif change == "radius 0":
        items = [*items[:3], dataclasses.replace(items[3], param1=0.0)]
    elif change == "mission command":
        items = [*items[:3], dataclasses.replace(items[3], command=16)]
    lines = write_waypoints(items).splitlines()
    return "\n".join([lines[0], "# a comment shifts the line numbers", *lines[1:]]) + "\n"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("two vertices", r"line 3: param1: a polygon needs >= 3 vertices, got 2"),
        ("radius 0", r"line 6: param1: a circle radius must be a positive number of metres: 0"),
        ("mission command", r"line 6: command: 16 is not a fence command"),
    ],
)
def test_bad_fence_files_name_the_line(change: str, message: str) -> None:
    with pytest.raises(WaypointsFormatError, match=message):
        read_fence_waypoints(_fence_text(change))


def test_rally_altitude_beyond_int16_names_the_line() -> None:
    items = rally_items(RALLY)
    text = write_waypoints([items[0], dataclasses.replace(items[1], z=40000.0)])
    with pytest.raises(WaypointsFormatError, match=r"line 3: z: 40000 m does not fit the int16"):
        read_rally_waypoints(text)


def test_a_mission_file_is_not_a_fence_file() -> None:
    home = MissionItem.home(-35.0, 149.0, 500.0)
    with pytest.raises(WaypointsFormatError, match="line 2: command: 16 is not a fence command"):
        read_fence_waypoints(write_waypoints([home]))
    with pytest.raises(WaypointsFormatError, match="line 2: command: 16 is not a rally point"):
        read_rally_waypoints(write_waypoints([home]))


def test_plan_files_give_their_geofence_and_rally_items(tmp_path: Path) -> None:
    path = tmp_path / "m.plan"
    home = MissionItem.home(-35.0, 149.0, 500.0)
    path.write_text(write_plan([home], geofence=FENCE, rally=RALLY))
    assert fence_from_items(load_fence_file(path)) == FENCE
    assert rally_from_items(load_rally_file(path)) == RALLY
    assert read_plan(path.read_text()).fence() == FENCE
    wpl = tmp_path / "f.waypoints"
    wpl.write_text(write_waypoints(fence_items(FENCE)))
    assert load_fence_file(wpl) == read_fence_waypoints(wpl.read_text())
    with pytest.raises(MissionFormatError, match="unknown mission file extension"):
        load_fence_file(tmp_path / "fence.csv")
