"""Where the vehicle is for a re-plan: the live link's latest position when it is fresh enough
(a re-plan does not wait a telemetry period for the next one), dead-reckoned over its age; the
next position report when the latest is too old, or when one after a given time is needed
(the position once held).

Positions are local `[x_m, y_m, alt_amsl_m]` (x east, y north).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.terrain import Terrain
from mission.geodesy import LocalFrame
from mission.link.telemetry import VehicleState, VehicleTracker

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Fix:
    """A position report: `state` (with a position), `at_s` the link clock time it arrived,
    `used_s` the time it was read; `time_scale` vehicle seconds per wall second."""

    state: VehicleState
    at_s: float
    used_s: float
    time_scale: float = 1.0

    @property
    def age_s(self) -> float:
        return max(self.used_s - self.at_s, 0.0)

    @property
    def velocity_en_m_s(self) -> tuple[float, float]:
        """(east, north); zero when the vehicle does not report it."""
        v = self.state.velocity_m_s
        return (0.0, 0.0) if v is None else (v.east, v.north)

    @property
    def speed_m_s(self) -> float:
        return math.hypot(*self.velocity_en_m_s)

    def reported_m(self, frame: LocalFrame) -> FloatArray:
        position = self.state.position
        assert position is not None
        east, north = frame.to_local(position.lat_deg, position.lon_deg)
        return np.array([float(east), float(north), position.alt_amsl_m])

    def now_m(self, frame: LocalFrame) -> FloatArray:
        """The reported position moved on by the velocity over the fix's age (vehicle time)."""
        east, north = self.velocity_en_m_s
        travelled_s = self.age_s * self.time_scale
        moved: FloatArray = self.reported_m(frame) + np.array(
            [east * travelled_s, north * travelled_s, 0.0]
        )
        return moved

    def report(self, frame: LocalFrame, ground_m: float) -> dict[str, Any]:
        """The report's `from_position`: the telemetry used and its age."""
        position, v = self.state.position, self.state.velocity_m_s
        assert position is not None
        x, y, alt = self.reported_m(frame)
        return {
            "lat_deg": position.lat_deg, "lon_deg": position.lon_deg,
            "alt_amsl_m": position.alt_amsl_m, "x_m": float(x), "y_m": float(y),
            "agl_m": float(alt - ground_m),
            "velocity_m_s": None if v is None else {"north": v.north, "east": v.east},
            "heading_deg": self.state.heading_deg, "mode": self.state.mode,
            "current_seq": self.state.mission.current_seq, "age_s": round(self.age_s, 3),
        }  # fmt: skip


def read_fix(
    tracker: VehicleTracker,
    max_age_s: float,
    timeout_s: float,
    time_scale: float = 1.0,
    newer_than_s: float | None = None,
) -> Fix | None:
    """The latest position if it arrived within `max_age_s` (and after `newer_than_s`, a link
    clock time, when given); else the next one, waited for up to `timeout_s`. None when the
    vehicle reports no usable position by then."""

    def usable(at_s: float | None) -> bool:
        if at_s is None or tracker.clock() - at_s > max_age_s:
            return False
        return newer_than_s is None or at_s > newer_than_s

    state, at_s = tracker.position_fix()
    if not usable(at_s):
        known = [t for t in (at_s, newer_than_s) if t is not None]
        tracker.wait_position(max(known) if known else None, timeout_s)
        state, at_s = tracker.position_fix()
        if not usable(at_s):
            return None
    if state.position is None or at_s is None:
        return None
    return Fix(state, at_s, tracker.clock(), time_scale)


def ground_at(terrain: Terrain, x_m: float, y_m: float) -> float:
    return float(terrain.height_at(np.array([x_m]), np.array([y_m]))[0])
