"""Points and polylines against a polygon in the plane: inside (boundary included) and proper
edge crossings. Pure numpy; points are `[x_m, y_m]`, a polygon is its vertices `(V, 2)` in order
(either orientation, simple or not: inside is the even-odd rule)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.geometry import point_segment_distance

FloatArray = NDArray[np.float64]
ON_EDGE_M = 1e-6


def points_in_polygon(points: FloatArray, polygon: FloatArray) -> NDArray[np.bool_]:
    """`(P, 2)` points against a polygon `(V, 2)`: inside or on its boundary."""
    points = np.asarray(points, dtype=np.float64)
    polygon = np.asarray(polygon, dtype=np.float64)
    px, py = points[:, 0:1], points[:, 1:2]
    ax, ay = polygon[None, :, 0], polygon[None, :, 1]
    bx, by = np.roll(ax, -1, axis=1), np.roll(ay, -1, axis=1)
    on_edge = point_segment_distance(ax, ay, bx, by, px, py).min(axis=1) <= ON_EDGE_M
    crosses = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
    inside = (crosses & (px < x_cross)).sum(axis=1) % 2 == 1
    result: NDArray[np.bool_] = inside | on_edge
    return result


def legs_cross_edges(path: FloatArray, polygon: FloatArray) -> bool:
    """True when some leg of the polyline `(M, 2)` properly crosses some polygon edge
    (touching a vertex or running along an edge does not count)."""
    path = np.asarray(path, dtype=np.float64)[:, :2]
    polygon = np.asarray(polygon, dtype=np.float64)
    p, r = path[:-1, None, :], (path[1:] - path[:-1])[:, None, :]
    q = polygon[None, :, :]
    s = np.roll(polygon, -1, axis=0)[None, :, :] - q
    denominator = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    qp = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]) / denominator
        u = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / denominator
    eps = 1e-9
    proper = (np.abs(denominator) > eps) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)
    return bool(proper.any())


def polyline_outside_polygon(path: FloatArray, polygon: FloatArray) -> str | None:
    """Why the straight legs of `path` `(M, >=2)` are not all inside `polygon`, or None.

    Exact for straight legs: every vertex inside, no leg properly crossing an edge, and every
    leg's midpoint inside (a leg that leaves through one vertex and returns through another)."""
    points = np.asarray(path, dtype=np.float64)[:, :2]
    outside = ~points_in_polygon(points, polygon)
    if outside.any():
        i = int(np.argmax(outside))
        return f"point ({points[i, 0]:.1f}, {points[i, 1]:.1f}) m is outside"
    if points.shape[0] < 2:
        return None
    if legs_cross_edges(points, polygon):
        return "a leg crosses an edge"
    # A leg can leave through one vertex and come back through another without a proper crossing.
    middles = 0.5 * (points[:-1] + points[1:])
    if not points_in_polygon(middles, polygon).all():
        return "a leg leaves it through its vertices"
    return None


def outside_depth_m(path: FloatArray, polygon: FloatArray) -> float:
    """How far outside `polygon` the polyline's vertices and leg midpoints reach (0 when all
    are inside): a measure of a boundary violation, not its exact maximum along the legs."""
    points = np.asarray(path, dtype=np.float64)[:, :2]
    if points.shape[0] >= 2:
        points = np.vstack([points, 0.5 * (points[:-1] + points[1:])])
    outside = ~points_in_polygon(points, polygon)
    if not outside.any():
        return 0.0
    poly = np.asarray(polygon, dtype=np.float64)
    ax, ay = poly[None, :, 0], poly[None, :, 1]
    bx, by = np.roll(ax, -1, axis=1), np.roll(ay, -1, axis=1)
    px, py = points[outside, 0:1], points[outside, 1:2]
    return float(point_segment_distance(ax, ay, bx, by, px, py).min(axis=1).max())
