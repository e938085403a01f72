"""Does the mission still to be flown enter a new collision zone? Checked exactly, as flown
legs: from the vehicle's position to its current item, then item to item to the end.

Pure numpy. Points are local `[x_m, y_m, alt_amsl_m]`; a threat is a capped cylinder whose
collision zone is its radius plus the UAV's diameter, up to its top plus the diameter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.exact import segment_threat_clearance

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Cylinder:
    x_m: float
    y_m: float
    radius_m: float
    top_m: float | None = None  # AMSL; None: unbounded


@dataclass(frozen=True)
class RoutePoint:
    """A positioned item of the mission, in the local frame."""

    seq: int
    point_m: FloatArray


@dataclass(frozen=True)
class Conflict:
    """The first leg of the remaining mission that enters a collision zone. `leg_index` 0 is
    the current leg (vehicle -> current item); `target_seq` is the item that leg flies to;
    `clearance_m` is negative (how deep the leg goes in)."""

    leg_index: int
    target_seq: int
    threat_index: int
    clearance_m: float

    @property
    def current_leg(self) -> bool:
        return self.leg_index == 0


def remaining_legs(
    position_m: FloatArray, route: Sequence[RoutePoint], current_seq: int
) -> tuple[FloatArray, list[int]]:
    """The polyline still to be flown `(L + 1, 3)` starting at the vehicle, and the seq each
    of its L legs flies to (items before `current_seq` are behind the vehicle)."""
    ahead = [point for point in route if point.seq >= current_seq]
    points = [np.asarray(position_m, dtype=np.float64).reshape(3)]
    points += [point.point_m for point in ahead]
    return np.vstack(points), [point.seq for point in ahead]


def leg_clearance_m(
    polyline_m: FloatArray, threats: Sequence[Cylinder], diameter_m: float
) -> FloatArray:
    """(L, K): each leg's exact horizontal clearance from each threat's collision zone
    (negative inside; +inf for a leg entirely above the threat's top + diameter)."""
    points = np.asarray(polyline_m, dtype=np.float64).reshape(-1, 3)
    if points.shape[0] < 2 or not threats:
        return np.full((max(points.shape[0] - 1, 0), len(threats)), np.inf)
    x = np.array([t.x_m for t in threats])
    y = np.array([t.y_m for t in threats])
    radius = np.array([t.radius_m for t in threats]) + diameter_m
    top = np.array([np.inf if t.top_m is None else t.top_m for t in threats]) + diameter_m
    return segment_threat_clearance(points[:-1], points[1:], x, y, radius, top)


def first_conflict(
    position_m: FloatArray,
    route: Sequence[RoutePoint],
    current_seq: int,
    threats: Sequence[Cylinder],
    diameter_m: float,
) -> Conflict | None:
    """The first remaining leg that enters (or touches) a collision zone of `threats`."""
    polyline, seqs = remaining_legs(position_m, route, current_seq)
    clearance = leg_clearance_m(polyline, threats, diameter_m)
    if clearance.size == 0:
        return None
    entering = clearance <= 0.0
    if not entering.any():
        return None
    leg = int(np.argmax(entering.any(axis=1)))
    threat = int(np.argmin(clearance[leg]))
    return Conflict(leg, seqs[leg], threat, float(clearance[leg, threat]))


def inside_zone(point_m: FloatArray, threats: Sequence[Cylinder], diameter_m: float) -> int | None:
    """The index of the first threat whose collision zone holds `point_m`, else None."""
    p = np.asarray(point_m, dtype=np.float64).reshape(3)
    for index, threat in enumerate(threats):
        top = np.inf if threat.top_m is None else threat.top_m + diameter_m
        near = np.hypot(p[0] - threat.x_m, p[1] - threat.y_m) < threat.radius_m + diameter_m
        if near and p[2] < top:
            return index
    return None
