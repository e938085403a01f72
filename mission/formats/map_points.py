"""What map exports show of a mission: the items with a position, and their AMSL altitude."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mission.frames import AltFrame, alt_frame_of
from mission.items import Command, MissionItem

GroundAtDeg = Callable[[float, float], float]  # (lat_deg, lon_deg) -> ground AMSL m

COMMAND_NAMES: dict[int, str] = {
    Command.NAV_WAYPOINT: "WAYPOINT",
    Command.NAV_RETURN_TO_LAUNCH: "RETURN_TO_LAUNCH",
    Command.NAV_LAND: "LAND",
    Command.NAV_TAKEOFF: "TAKEOFF",
    Command.DO_CHANGE_SPEED: "DO_CHANGE_SPEED",
}


def command_name(command: int) -> str:
    return COMMAND_NAMES.get(int(command), f"MAV_CMD {command}")


@dataclass(frozen=True, slots=True)
class MapPoint:
    """A positioned item: degrees from the degE7 integers, altitude AMSL (None if unknown)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float | None
    properties: dict[str, Any]


def map_points(
    items: Sequence[MissionItem], home_amsl_m: float, ground_at_deg: GroundAtDeg | None = None
) -> list[MapPoint]:
    """Items with a global position (not 0, 0), home (seq 0) first, altitudes as AMSL."""
    points = []
    for seq, item in enumerate(items):
        frame = alt_frame_of(item.frame)
        if frame is None or (item.x == 0 and item.y == 0):
            continue
        alt_amsl_m: float | None
        if seq == 0 or frame is AltFrame.AMSL:
            alt_amsl_m = item.z
        elif frame is AltFrame.RELATIVE:
            alt_amsl_m = item.z + home_amsl_m
        elif ground_at_deg is not None:
            alt_amsl_m = item.z + float(ground_at_deg(item.lat_deg, item.lon_deg))
        else:
            alt_amsl_m = None
        properties = {
            "seq": seq,
            "name": "home" if seq == 0 else f"{seq} {command_name(item.command)}",
            "command": int(item.command),
            "command_name": "HOME" if seq == 0 else command_name(item.command),
            "frame": int(item.frame),
            "alt_frame": "amsl" if seq == 0 else frame.value,
            "alt_m": item.z,
            "alt_amsl_m": alt_amsl_m,
        }
        if item.command == Command.NAV_WAYPOINT and seq > 0:
            properties["acceptance_radius_m"] = item.param2
        points.append(MapPoint(item.lat_deg, item.lon_deg, alt_amsl_m, properties))
    return points


def validated_path_lla(path_lla: ArrayLike) -> NDArray[np.float64]:
    """The path `(M >= 2, 3)` `[lat_deg, lon_deg, alt_amsl_m]` as floats; ValueError otherwise."""
    path = np.asarray(path_lla, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise ValueError(f"path_lla must have shape (M >= 2, 3), got {path.shape}")
    if not np.isfinite(path).all():
        raise ValueError("path_lla holds NaN or infinite values")
    return path
