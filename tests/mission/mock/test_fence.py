"""Fence items -> areas, and breach tests against positions placed in local metres."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from mission.items import Frame, MissionItem, MissionType, deg_to_e7
from mission.mock.fence import Fence, breached, fence_from_items
from tests.mission.mock.flying import at


def fence_item(command: int, north_m: float, east_m: float, param1: float) -> MissionItem:
    lat, lon = at(north_m, east_m)
    return MissionItem(
        seq=0,
        frame=Frame.GLOBAL_INT,
        command=command,
        param1=param1,
        x=deg_to_e7(lat),
        y=deg_to_e7(lon),
        mission_type=MissionType.FENCE,
    )


def square(
    command: int, half_m: float, north_m: float = 0.0, east_m: float = 0.0
) -> list[MissionItem]:
    corners = [(-1, -1), (-1, 1), (1, 1), (1, -1)]
    return [fence_item(command, north_m + n * half_m, east_m + e * half_m, 4) for n, e in corners]


def test_items_become_circles_polygons_and_a_return_point() -> None:
    items = [
        fence_item(5000, 0, 0, 0),
        *square(5001, 500),
        fence_item(5004, 100, 100, 30),
        *square(5002, 50, 300, 300),
        fence_item(5003, 0, 0, 900),
        *square(5001, 10)[:2],  # an incomplete polygon (2 of 4 vertices) is ignored
    ]
    fence = fence_from_items(items)
    assert fence.return_point is not None
    assert [(c.inclusion, c.radius_m) for c in fence.circles] == [(False, 30.0), (True, 900.0)]
    assert [(p.inclusion, len(p.vertices)) for p in fence.polygons] == [(True, 4), (False, 4)]
    assert not fence.empty and Fence().empty


@given(st.floats(0, 2000), st.floats(0, 2 * math.pi), st.floats(10, 1000))
def test_a_circle_is_breached_inside_an_exclusion_and_outside_an_inclusion(
    distance_m: float, bearing: float, radius_m: float
) -> None:
    if abs(distance_m - radius_m) < 0.01:  # too close to the edge to tell
        return
    lat, lon = at(distance_m * math.cos(bearing), distance_m * math.sin(bearing))
    inside = distance_m < radius_m
    exclusion = fence_from_items([fence_item(5004, 0, 0, radius_m)])
    inclusion = fence_from_items([fence_item(5003, 0, 0, radius_m)])
    assert breached(exclusion, lat, lon, union_of_inclusions=False) == inside
    assert breached(inclusion, lat, lon, union_of_inclusions=False) == (not inside)


@given(st.floats(-900, 900), st.floats(-900, 900), st.floats(20, 800))
def test_a_polygon_contains_exactly_the_points_inside_it(
    north_m: float, east_m: float, half_m: float
) -> None:
    if min(abs(abs(north_m) - half_m), abs(abs(east_m) - half_m)) < 0.01:
        return
    inside = abs(north_m) < half_m and abs(east_m) < half_m
    lat, lon = at(north_m, east_m)
    assert breached(fence_from_items(square(5002, half_m)), lat, lon, False) == inside
    assert breached(fence_from_items(square(5001, half_m)), lat, lon, False) == (not inside)


def test_several_inclusions_intersect_for_ardupilot_and_unite_for_px4() -> None:
    fence = fence_from_items([*square(5001, 100, 0, 0), *square(5001, 100, 0, 150)])
    only_in_first = at(0, -50)
    in_both = at(0, 75)
    assert breached(fence, *only_in_first, union_of_inclusions=False)
    assert not breached(fence, *only_in_first, union_of_inclusions=True)
    assert not breached(fence, *in_both, union_of_inclusions=False)
    assert breached(fence, *at(0, 600), union_of_inclusions=True)
