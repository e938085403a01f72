"""The mission a vehicle flies, mapped into a scenario's local frame: its positioned items
as `RoutePoint`s, its cruise speed and its end action.

`items` are numbered as the vehicle numbers them (ArduPilot: home at seq 0; PX4: no home).
A take-off climbs where the vehicle is and is not a route point; an RTL flies home at the
altitude it had (the climb to the RTL altitude is not modelled); LAND at 0/0 lands in place.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gcs_planner.replan.conflict import RoutePoint
from mission.geodesy import LocalFrame
from mission.items import Frame, MissionItem

WAYPOINT, SPLINE_WAYPOINT, RTL, LAND, TAKEOFF, CHANGE_SPEED = 16, 82, 20, 21, 22, 178
LOITERS = frozenset({17, 18, 19})
_POSITIONED = frozenset({WAYPOINT, SPLINE_WAYPOINT, LAND, *LOITERS})
_RELATIVE = frozenset({Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_RELATIVE_ALT_INT})
_TERRAIN = frozenset({Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})


@dataclass(frozen=True)
class FlownMission:
    route: list[RoutePoint]
    speed_m_s: float | None  # the last DO_CHANGE_SPEED, None without one
    end: str  # "rtl", "land" or "none"


def map_mission(
    items: Sequence[MissionItem],
    frame: LocalFrame,
    home: tuple[float, float, float],
    ground_at: Callable[[float, float], float],
    home_item: bool = True,
) -> FlownMission:
    """`home` is (lat_deg, lon_deg, alt_amsl_m); `ground_at(x_m, y_m)` the terrain AMSL;
    `home_item`: seq 0 is the home row (ArduPilot), not an item to fly."""
    route: list[RoutePoint] = []
    speed: float | None = None
    end = "none"
    last_alt = home[2]
    for item in items[1:] if home_item else items:
        if item.command == CHANGE_SPEED and item.param2 > 0:
            speed = float(item.param2)
        if item.command == RTL:
            east, north = frame.to_local(home[0], home[1])
            route.append(RoutePoint(item.seq, np.array([float(east), float(north), last_alt])))
            end = "rtl"
            continue
        if item.command not in _POSITIONED or item.frame == Frame.MISSION:
            continue
        if item.x == 0 and item.y == 0:
            if not route:
                continue
            x, y = float(route[-1].point_m[0]), float(route[-1].point_m[1])
        else:
            east, north = frame.to_local(item.lat_deg, item.lon_deg)
            x, y = float(east), float(north)
        alt = _amsl(item, home[2], ground_at(x, y), last_alt)
        if item.command == LAND:
            end = "land"
        last_alt = alt
        route.append(RoutePoint(item.seq, np.array([x, y, alt])))
    return FlownMission(route, speed, end)


def _amsl(item: MissionItem, home_amsl_m: float, ground_m: float, last_alt_m: float) -> float:
    if not np.isfinite(item.z):
        return last_alt_m
    if item.frame in _RELATIVE:
        return home_amsl_m + float(item.z)
    if item.frame in _TERRAIN:
        return ground_m + float(item.z)
    return float(item.z)
