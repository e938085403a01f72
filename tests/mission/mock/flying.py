"""Helpers for flight tests: missions in local metres, and how far a track strays from its legs."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

from mission.items import Frame, MissionItem
from mission.mock.kinematics import moved, offset_m

HOME = (-35.363262, 149.165237, 584.0)
REL = Frame.GLOBAL_RELATIVE_ALT_INT


def at(north_m: float, east_m: float) -> tuple[float, float]:
    """The position `north_m`/`east_m` from HOME."""
    return moved(HOME[0], HOME[1], north_m, east_m)


def local(lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """(north_m, east_m) of a position from HOME."""
    return offset_m(HOME[0], HOME[1], lat_deg, lon_deg)


def mission(
    points_m: Sequence[tuple[float, float, float]],
    end: str = "rtl",
    takeoff_m: float = 30.0,
    speed_m_s: float | None = None,
    home_item: bool = True,
) -> list[MissionItem]:
    """Home, take-off, [speed], waypoints at (north_m, east_m, alt above home), then RTL/LAND."""
    items = [MissionItem.home(*HOME)] if home_item else []
    items.append(MissionItem.takeoff(HOME[0], HOME[1], takeoff_m, REL))
    if speed_m_s is not None:
        items.append(MissionItem.change_speed(speed_m_s))
    items += [MissionItem.waypoint(*at(n, e), alt, REL) for n, e, alt in points_m]
    if end == "rtl":
        items.append(MissionItem.return_to_launch(REL))
    elif end == "land":
        last = items[-1]
        items.append(MissionItem.land(last.lat_deg, last.lon_deg, REL))
    return [item.with_seq(seq) for seq, item in enumerate(items)]


def segment_distance_m(
    p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]
) -> float:
    (pn, pe), (an, ae), (bn, be) = p, a, b
    dn, de = bn - an, be - ae
    length2 = dn * dn + de * de
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((pn - an) * dn + (pe - ae) * de) / length2))
    return math.hypot(pn - (an + t * dn), pe - (ae + t * de))


def off_route_m(
    track: Sequence[tuple[float, float]], route: Sequence[tuple[float, float]]
) -> float:
    """The farthest any track point (lat, lon) is from the polyline through `route` (lat, lon)."""
    points = [local(*point) for point in route]
    legs = list(itertools.pairwise(points)) or [(points[0], points[0])]
    return max(
        min(segment_distance_m(local(lat, lon), a, b) for a, b in legs) for lat, lon in track
    )
