"""Straight legs of a route over terrain: AGL windows, climb limits, exact checks, altitudes.

A leg from a to b is flown with its altitude linear between the ends. If the AGL at both ends
lies in the leg's *window* [low, high], the AGL stays in the band along the whole leg: with
the ground chord (the line joining the ground at both ends) between `chord_min` and `chord_max`
above the ground, the AGL at any point is the (linear) end AGL plus the chord's height there,
so low = min_agl - chord_min and high = max_agl - chord_max suffice (`exact.agl_extremes` gives
the chord's extremes exactly). A threat whose collision zone (+ 1 m) the leg crosses either
closes the window (unbounded height) or raises `low` so the whole leg is above `top + D`
(conservatively over the lower end's ground). Climb limits (`max_climb_deg`,
`max_descent_deg` of the problem, when it has them) bound the altitude change per metre.

A route's altitudes: vertex i's AGL must lie in the windows of both its legs; with climb limits,
a forward pass keeps the reachable altitude interval of every vertex and a backward pass picks
one altitude per vertex inside it, as close as possible to a preferred share of the window.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.exact import agl_extremes, segment_threat_clearance
from gcs_planner.planning.geometry import point_segment_distance
from gcs_planner.planning.polygon import points_in_polygon
from gcs_planner.planning.problem import PlanningProblem

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
THREAT_MARGIN_M = 1.0  # horizontal room kept from every collision zone
_TOLERANCE_M = 1e-6
_CHUNK = 4096  # legs per block of the boundary check


def band_margin_m(problem: PlanningProblem) -> float:
    """AGL kept free inside the band at route vertices (float32 rounding, spline bulges)."""
    return 0.04 * (problem.max_agl_m - problem.min_agl_m)


def climb_tangents(problem: PlanningProblem) -> tuple[float, float]:
    """(largest climb, largest descent) as altitude change per horizontal metre; inf when the
    problem sets no limit."""
    tangents = [
        math.inf if limit is None else math.tan(math.radians(limit))
        for limit in (problem.max_climb_deg, problem.max_descent_deg)
    ]
    return tangents[0], tangents[1]


def climb_ok(rise_m: FloatArray, run_m: FloatArray, up: float, down: float) -> BoolArray:
    """Legs rising `rise_m` over `run_m` horizontal metres within the climb tangents."""
    with np.errstate(invalid="ignore"):
        result: BoolArray = ((rise_m <= up * run_m) | (up == math.inf)) & (
            (-rise_m <= down * run_m) | (down == math.inf)
        )
    return result


def threat_window(
    problem: PlanningProblem,
    a_xy: FloatArray,
    b_xy: FloatArray,
    ground_a: FloatArray,
    ground_b: FloatArray,
    low: FloatArray,
    high: FloatArray,
    margin_m: float,
) -> tuple[FloatArray, FloatArray]:
    """The windows `low`, `high` ((S,) AGL at both ends) narrowed by the threats the (S, 2)
    legs a-b cross: closed for a threat of unbounded height, else raised above its top."""
    low, high = low.copy(), high.copy()
    if problem.n_threats == 0 or a_xy.shape[0] == 0:
        return low, high
    mid = 0.5 * (a_xy + b_xy)
    half = 0.5 * np.hypot(*(b_xy - a_xy).T)
    floor_m = np.minimum(ground_a, ground_b)
    for k in range(problem.n_threats):
        reach = problem.collision_radius_m[k] + THREAT_MARGIN_M
        centre = (problem.threat_x_m[k], problem.threat_y_m[k])
        near = np.flatnonzero(np.hypot(mid[:, 0] - centre[0], mid[:, 1] - centre[1]) < reach + half)
        if near.size == 0:
            continue
        gap = point_segment_distance(
            a_xy[near, 0], a_xy[near, 1], b_xy[near, 0], b_xy[near, 1], *centre
        )
        cut = near[gap < reach]
        if math.isinf(problem.clear_above_m[k]):
            high[cut] = -np.inf
        else:
            need = problem.clear_above_m[k] + margin_m - floor_m[cut]
            low[cut] = np.maximum(low[cut], need)
    return low, high


def leaves_boundary_m(problem: PlanningProblem, a_xy: FloatArray, b_xy: FloatArray) -> FloatArray:
    """(S,) how far the straight legs a-b ((S, 2) each) leave the scenario's boundary polygon:
    the farthest of their ends and midpoint outside it, at least 1 mm for a leg that properly
    crosses an edge (the rules of `polygon.polyline_outside_polygon`); zeros without one."""
    depth = np.zeros(a_xy.shape[0])
    polygon = problem.boundary_m
    if polygon is None or a_xy.shape[0] == 0:
        return depth
    q = polygon[None, :, :2]
    edge = np.roll(polygon[:, :2], -1, axis=0)[None, :, :] - q
    for lo in range(0, a_xy.shape[0], _CHUNK):
        a, b = a_xy[lo : lo + _CHUNK], b_xy[lo : lo + _CHUNK]
        for point in (a, b, 0.5 * (a + b)):
            outside = ~points_in_polygon(point, polygon)
            if outside.any():
                gap = point_segment_distance(
                    q[..., 0], q[..., 1], q[..., 0] + edge[..., 0], q[..., 1] + edge[..., 1],
                    point[outside, 0:1], point[outside, 1:2],
                ).min(axis=1)  # fmt: skip
                part = depth[lo : lo + _CHUNK]
                part[outside] = np.maximum(part[outside], gap)
        r = (b - a)[:, None, :]
        qp = q - a[:, None, :]
        denominator = r[..., 0] * edge[..., 1] - r[..., 1] * edge[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qp[..., 0] * edge[..., 1] - qp[..., 1] * edge[..., 0]) / denominator
            u = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / denominator
        eps = 1e-9
        inner = (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)
        crossing = ((np.abs(denominator) > eps) & inner).any(axis=1)
        depth[lo : lo + _CHUNK] = np.where(
            crossing, np.maximum(depth[lo : lo + _CHUNK], 1e-3), depth[lo : lo + _CHUNK]
        )
    return depth


def leg_windows(
    problem: PlanningProblem, a_xy: FloatArray, b_xy: FloatArray, margin_m: float
) -> tuple[FloatArray, FloatArray]:
    """Exact AGL windows (low, high), each (S,), of the (S, 2) legs a-b, `margin_m` inside the
    band, narrowed by the threats they cross."""
    terrain = problem.terrain
    ground_a = terrain.height_at(a_xy[:, 0], a_xy[:, 1])
    ground_b = terrain.height_at(b_xy[:, 0], b_xy[:, 1])
    chord = agl_extremes(
        terrain, np.column_stack([a_xy, ground_a]), np.column_stack([b_xy, ground_b])
    )
    low = problem.min_agl_m + margin_m - chord.min_agl_m
    high = problem.max_agl_m - margin_m - chord.max_agl_m
    high = np.where(leaves_boundary_m(problem, a_xy, b_xy) > 0.0, -np.inf, high)
    return threat_window(problem, a_xy, b_xy, ground_a, ground_b, low, high, margin_m)


def legs_violation_m(problem: PlanningProblem, polyline: FloatArray) -> FloatArray:
    """(M - 1,) how far each straight leg of the (M, 3) [x, y, alt_amsl] polyline is from
    feasible, metres (0: it passes): see `segments_violation_m`."""
    return segments_violation_m(problem, polyline[:-1], polyline[1:])


def segments_violation_m(problem: PlanningProblem, a: FloatArray, b: FloatArray) -> FloatArray:
    """(S,) how far each straight segment a-b ((S, 3) [x, y, alt_amsl] each) is from feasible,
    metres (0: it passes): AGL-band excess (exact), depth into collision zones, altitude change
    beyond the climb limits, and leaving the map or the scenario's boundary polygon."""
    terrain = problem.terrain
    extremes = agl_extremes(terrain, a, b)
    excess = np.maximum(problem.min_agl_m - extremes.min_agl_m, 0.0)
    excess += np.maximum(extremes.max_agl_m - problem.max_agl_m, 0.0)
    if problem.n_threats:
        clearance = segment_threat_clearance(
            a,
            b,
            problem.threat_x_m,
            problem.threat_y_m,
            problem.collision_radius_m,
            problem.clear_above_m,
        )
        excess += np.maximum(-clearance, 0.0).sum(axis=1)
    up, down = climb_tangents(problem)
    horizontal = np.hypot(*(b[:, :2] - a[:, :2]).T)
    rise = b[:, 2] - a[:, 2]
    if up < math.inf:
        excess += np.maximum(rise - up * horizontal, 0.0)
    if down < math.inf:
        excess += np.maximum(-rise - down * horizontal, 0.0)
    excess += leaves_boundary_m(problem, a[:, :2], b[:, :2])
    for end in (a, b):
        excess += np.maximum(-end[:, :2], 0.0).sum(axis=1)
        excess += np.maximum(end[:, 0] - terrain.width_m, 0.0)
        excess += np.maximum(end[:, 1] - terrain.height_m, 0.0)
    result: FloatArray = np.where(excess > _TOLERANCE_M, excess, 0.0)
    return result


def route_altitudes(
    problem: PlanningProblem,
    xy: FloatArray,
    low: FloatArray,
    high: FloatArray,
    prefer: float = 0.5,
    end_slack_m: float = 0.0,
) -> FloatArray | None:
    """Altitudes AMSL (M,) for the (M, 2) route vertices (start and goal included, their
    altitudes fixed by the problem) such that each vertex's AGL lies in the windows (M - 1,)
    of its legs and every leg keeps the climb limits; at each vertex as close as the limits
    allow to `prefer` (0 low .. 1 high) of its window. The fixed start and goal may use
    `end_slack_m` of the windows' margin. None when no such altitudes exist."""
    ground = problem.terrain.height_at(xy[:, 0], xy[:, 1])
    lo = np.maximum(np.r_[-np.inf, low], np.r_[low, -np.inf]) + ground
    hi = np.minimum(np.r_[np.inf, high], np.r_[high, np.inf]) + ground
    lo[0] = hi[0] = problem.start_m[2]
    lo[-1] = hi[-1] = problem.goal_m[2]
    slack = end_slack_m + _TOLERANCE_M
    ends_ok = (low[0] - slack <= problem.start_m[2] - ground[0] <= high[0] + slack) and (
        low[-1] - slack <= problem.goal_m[2] - ground[-1] <= high[-1] + slack
    )
    if not ends_ok or np.any(lo > hi + _TOLERANCE_M):
        return None
    up, down = climb_tangents(problem)
    run = np.hypot(*np.diff(xy, axis=0).T)
    reach_lo, reach_hi = lo.copy(), hi.copy()
    for i in range(1, len(xy)):  # forward: what is reachable from the start
        reach_lo[i] = max(lo[i], reach_lo[i - 1] - down * run[i - 1])
        reach_hi[i] = min(hi[i], reach_hi[i - 1] + up * run[i - 1])
        if reach_lo[i] > reach_hi[i] + _TOLERANCE_M:
            return None
    z = np.empty(len(xy))
    z[-1] = problem.goal_m[2]
    for i in range(len(xy) - 2, -1, -1):  # backward: pick within reach of the next vertex
        top = min(reach_hi[i], z[i + 1] + down * run[i])
        bottom = max(reach_lo[i], z[i + 1] - up * run[i])
        if bottom > top + _TOLERANCE_M:
            return None
        target = lo[i] + prefer * (hi[i] - lo[i]) if i else problem.start_m[2]
        z[i] = min(max(target, bottom), top)
    z[0] = problem.start_m[2]
    return z
