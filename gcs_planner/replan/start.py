"""Where the new path starts: the vehicle projected ahead, clamped into the AGL band, with a
short lead-in leg along its heading so that the first leg of the new path never asks it to
turn back at speed.

Pure numpy. Positions are local `[x_m, y_m, alt_amsl_m]` (x east, y north).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
GroundAt = Callable[[float, float], float]  # terrain height AMSL at (x_m, y_m)
LATERAL_ACCEL_M_S2 = 3.0  # a multirotor turning at ~17 deg of bank
STOPPED_M_S = 0.5  # slower than this the vehicle turns on the spot


@dataclass(frozen=True)
class StartPoint:
    """`takeover_m` is where the vehicle should be when the new mission takes over (its
    position projected by its velocity over `lead_time_s`, altitude clamped into the band);
    `planner_start_m` is where the planned path begins: `lead_in_m` further along the heading
    (the same point when the vehicle is stopped). `heading_deg` is None when stopped."""

    position_m: FloatArray
    takeover_m: FloatArray
    planner_start_m: FloatArray
    lead_time_s: float
    lead_in_m: float
    speed_m_s: float
    heading_deg: float | None


def turn_radius_m(speed_m_s: float, lateral_accel_m_s2: float = LATERAL_ACCEL_M_S2) -> float:
    """The radius the vehicle turns at `speed_m_s` with `lateral_accel_m_s2`."""
    return speed_m_s * speed_m_s / lateral_accel_m_s2


def stopping_distance_m(speed_m_s: float, decel_m_s2: float = LATERAL_ACCEL_M_S2) -> float:
    """How far the vehicle flies while it brakes from `speed_m_s` to a stop."""
    return speed_m_s * speed_m_s / (2.0 * decel_m_s2)


def clamp_altitude(alt_amsl_m: float, ground_m: float, min_agl_m: float, max_agl_m: float) -> float:
    """`alt_amsl_m` moved into [ground + min_agl_m, ground + max_agl_m]."""
    return float(min(max(alt_amsl_m, ground_m + min_agl_m), ground_m + max_agl_m))


def project_start(
    position_m: FloatArray,
    velocity_en_m_s: tuple[float, float],
    lead_time_s: float,
    ground_at: GroundAt,
    band_m: tuple[float, float],
    heading_deg: float | None = None,
    lateral_accel_m_s2: float = LATERAL_ACCEL_M_S2,
) -> StartPoint:
    """The start of the new path for a vehicle at `position_m` moving at `velocity_en_m_s`
    (east, north). The heading is the velocity's direction; `heading_deg` (0 north, 90 east)
    only when the velocity is too small to tell."""
    if not lead_time_s >= 0:
        raise ValueError(f"lead_time_s must be >= 0, got {lead_time_s}")
    position = np.asarray(position_m, dtype=np.float64).reshape(3)
    east, north = velocity_en_m_s
    speed = math.hypot(east, north)
    moving = speed >= STOPPED_M_S
    if moving:
        direction = np.array([east / speed, north / speed])
        heading: float | None = math.degrees(math.atan2(east, north)) % 360.0
    elif heading_deg is not None:
        rad = math.radians(heading_deg)
        direction, heading = np.array([math.sin(rad), math.cos(rad)]), heading_deg % 360.0
    else:
        direction, heading = np.zeros(2), None
    travelled = speed * lead_time_s if moving else 0.0
    lead_in = turn_radius_m(speed, lateral_accel_m_s2) if moving else 0.0
    takeover = _in_band(position[:2] + travelled * direction, position[2], ground_at, band_m)
    start = _in_band(position[:2] + (travelled + lead_in) * direction, takeover[2], ground_at,
                     band_m)  # fmt: skip
    return StartPoint(position, takeover, start, lead_time_s, lead_in, speed, heading)


def _in_band(
    xy: FloatArray, alt_amsl_m: float, ground_at: GroundAt, band_m: tuple[float, float]
) -> FloatArray:
    ground = float(ground_at(float(xy[0]), float(xy[1])))
    return np.array([xy[0], xy[1], clamp_altitude(alt_amsl_m, ground, *band_m)])


def turn_angle_deg(heading_deg: float | None, a_m: FloatArray, b_m: FloatArray) -> float:
    """How far the leg a -> b turns from `heading_deg` (0..180; 0 when stopped or no leg)."""
    dx, dy = float(b_m[0] - a_m[0]), float(b_m[1] - a_m[1])
    if heading_deg is None or math.hypot(dx, dy) < 1e-9:
        return 0.0
    leg = math.degrees(math.atan2(dx, dy))
    return abs((leg - heading_deg + 180.0) % 360.0 - 180.0)
