"""The geofence a feasible plan implies, in the local frame, and the check of a path against it.

Fence circles and polygons are vertical prisms without a top (ArduPilot, PX4), so a threat can
be an exclusion circle only when the planned path never flies over its disc: the horizontal
distance from every leg of the dense path to the threat's axis is at least `radius_m`. Unbounded
threats always qualify (a feasible path stays outside R + D). The inclusion polygon is the
scenario's `boundary`, else the terrain's extent. The check is exact for a polyline:
segment-to-axis distances for the circles, `polygon.polyline_outside_polygon` for the polygon.

Pure numpy, no I/O. Points are `[x_m, y_m]` in the local frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.geometry import point_segment_distance
from gcs_planner.planning.polygon import points_in_polygon, polyline_outside_polygon
from gcs_planner.planning.problem import PlanningProblem

FloatArray = NDArray[np.float64]
_TOLERANCE_M = 1e-6
BOUNDARY = "boundary"
TERRAIN_EXTENT = "terrain extent"


@dataclass(frozen=True)
class FenceCircle:
    threat: int
    x_m: float
    y_m: float
    radius_m: float


@dataclass(frozen=True)
class LeftOut:
    threat: int
    reason: str


@dataclass(frozen=True)
class Fence:
    """An inclusion polygon `(V, 2)` and exclusion circles, with the threats left out.
    `polygon_source` says where the polygon came from: BOUNDARY or TERRAIN_EXTENT."""

    polygon_m: FloatArray
    circles: list[FenceCircle] = field(default_factory=list)
    left_out: list[LeftOut] = field(default_factory=list)
    polygon_source: str = TERRAIN_EXTENT


@dataclass(frozen=True)
class FenceCheck:
    inside: bool
    reasons: list[str] = field(default_factory=list)


def terrain_extent(problem: PlanningProblem) -> FloatArray:
    """The terrain's extent as a counter-clockwise polygon `(4, 2)`."""
    w, h = problem.terrain.width_m, problem.terrain.height_m
    return np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]], dtype=np.float64)


def fence_for_path(
    problem: PlanningProblem, path_local: FloatArray, boundary_m: FloatArray | None = None
) -> Fence:
    """The fence of a plan: `path_local` `(M, >=2)` is the dense flown path. The polygon is
    `boundary_m`, else the problem's boundary, else the terrain's extent."""
    if boundary_m is None:
        boundary_m = problem.boundary_m
    if boundary_m is None:
        polygon, source = terrain_extent(problem), TERRAIN_EXTENT
    else:
        polygon, source = np.asarray(boundary_m, dtype=np.float64), BOUNDARY
    distance = _path_axis_distance(np.asarray(path_local, dtype=np.float64), problem)
    circles: list[FenceCircle] = []
    left_out: list[LeftOut] = []
    for k in range(problem.n_threats):
        radius = float(problem.threat_radius_m[k])
        if distance[k] + _TOLERANCE_M >= radius:
            x, y = float(problem.threat_x_m[k]), float(problem.threat_y_m[k])
            circles.append(FenceCircle(k, x, y, radius))
        else:
            top = float(problem.threat_top_m[k])
            left_out.append(
                LeftOut(
                    k,
                    f"the path flies over it ({distance[k]:.1f} m from its axis, above its "
                    f"top at {top:g} m AMSL): a fence circle has no top",
                )
            )
    return Fence(polygon_m=polygon, circles=circles, left_out=left_out, polygon_source=source)


def check_path_in_fence(path_local: FloatArray, fence: Fence) -> FenceCheck:
    """Exact: every leg of the polyline `(M, >=2)` inside the polygon and outside every
    circle."""
    path = np.asarray(path_local, dtype=np.float64)[:, :2]
    reasons: list[str] = []
    outside = polyline_outside_polygon(path, fence.polygon_m)
    if outside is not None:
        reasons.append(f"the path leaves the fence polygon ({fence.polygon_source}): {outside}")
    if path.shape[0] < 2:
        path = np.vstack([path, path])
    for circle in fence.circles:
        d = point_segment_distance(
            path[:-1, 0],
            path[:-1, 1],
            path[1:, 0],
            path[1:, 1],
            np.array(circle.x_m),
            np.array(circle.y_m),
        )
        if d.size and float(d.min()) + _TOLERANCE_M < circle.radius_m:
            reasons.append(
                f"the path enters the exclusion circle of threats[{circle.threat}] by "
                f"{circle.radius_m - float(d.min()):.1f} m"
            )
    return FenceCheck(inside=not reasons, reasons=reasons)


def _path_axis_distance(path: FloatArray, problem: PlanningProblem) -> FloatArray:
    """`(K,)` smallest horizontal distance from the polyline to each threat's axis."""
    if problem.n_threats == 0:
        return np.zeros(0)
    if path.shape[0] < 2:
        path = np.vstack([path, path])
    a, b = path[:-1, None, :], path[1:, None, :]
    d = point_segment_distance(
        a[..., 0], a[..., 1], b[..., 0], b[..., 1], problem.threat_x_m, problem.threat_y_m
    )
    result: FloatArray = d.min(axis=0)
    return result


__all__ = [
    "BOUNDARY",
    "TERRAIN_EXTENT",
    "Fence",
    "FenceCheck",
    "FenceCircle",
    "LeftOut",
    "check_path_in_fence",
    "fence_for_path",
    "points_in_polygon",
    "terrain_extent",
]
