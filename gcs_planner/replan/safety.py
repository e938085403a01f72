"""When a re-plan must stop the vehicle: before planning (it could reach a new collision zone
before a new mission takes over), or at a deadline while it flies on (it must not pass the
take-over point the plan assumes, nor come too close to a leg in danger to stop before it).

Pure numpy. Positions are local `[x_m, y_m, alt_amsl_m]`; speeds are vehicle metres per vehicle
second; `time_scale` is vehicle seconds per wall second, and the times here are wall seconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gcs_planner.replan.conflict import Conflict, Cylinder, FloatArray, RoutePoint, remaining_legs
from gcs_planner.replan.start import STOPPED_M_S, stopping_distance_m, turn_radius_m
from mission.link.replace import URGENT_RESEND_S


def within_reach(
    position_m: FloatArray,
    speed_m_s: float,
    lead_s: float,
    time_scale: float,
    threats: Sequence[Cylinder],
    diameter_m: float,
) -> bool:
    """Could the vehicle reach a collision zone of `threats` (straight-line distance, a lower
    bound of the distance along its route) within `lead_s`, plus a turn?"""
    reach_m = speed_m_s * lead_s * time_scale + turn_radius_m(speed_m_s)
    gaps = [
        math.hypot(position_m[0] - t.x_m, position_m[1] - t.y_m) - t.radius_m - diameter_m
        for t in threats
    ]
    return min(gaps, default=math.inf) < reach_m


def takeover_deadline_s(
    position_m: FloatArray,
    speed_m_s: float,
    route: Sequence[RoutePoint],
    current_seq: int,
    conflict: Conflict,
    lead_s: float,
    time_scale: float,
) -> float:
    """Wall seconds from now until the new mission must be active: `lead_s`, when the vehicle
    reaches the take-over point the plan assumes (it then brakes into the lead-in leg, which
    the plan checks clear), or sooner, the last moment it can still stop (braking, plus one
    urgent command re-send) before the first leg in danger (`conflict`) begins."""
    if speed_m_s < STOPPED_M_S:
        return lead_s
    points, _ = remaining_legs(position_m, route, current_seq)
    legs = np.diff(points[: conflict.leg_index + 1, :2], axis=0)
    to_leg_m = float(np.linalg.norm(legs, axis=1).sum())
    stop_s = stopping_distance_m(speed_m_s) / speed_m_s + URGENT_RESEND_S
    to_leg_s = (to_leg_m / speed_m_s - stop_s) / time_scale
    return max(0.0, min(lead_s, to_leg_s))
