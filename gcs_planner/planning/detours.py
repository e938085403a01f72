"""Detour alternatives: distinct routes round the discs, one per choice of sides.

For the discs nearest the start-goal line, each is forced to be passed on its left or its right
side (a ray from its centre, perpendicular to the start-goal line, is made impassable on the
other side); the shortest path of each combination (`visibility.solve` on the same graph) is one
alternative. Pure numpy/scipy.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.geometry import (
    cumulative_arc_length,
    point_segment_distance,
    points_at_arc_length,
)
from gcs_planner.planning.visibility import (
    Bounds,
    DetourPath,
    Disc,
    Point,
    VisibilityGraph,
    build_graph,
    check_endpoints,
    disc_arrays,
    solve,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
_TWO_PI = 2.0 * math.pi


def _ray_crossings(graph: VisibilityGraph, origin: FloatArray, u: FloatArray) -> BoolArray:
    """(E,) mask: the edge crosses the ray origin + t u, t > 0."""
    p, q = graph.points[graph.edge_a], graph.points[graph.edge_b]
    d = q - p
    denom = u[0] * d[:, 1] - u[1] * d[:, 0]
    safe = np.where(np.abs(denom) < 1e-15, 1.0, denom)
    w = p - origin
    t = (w[:, 0] * d[:, 1] - w[:, 1] * d[:, 0]) / safe
    s = (w[:, 0] * u[1] - w[:, 1] * u[0]) / safe
    hits = (np.abs(denom) >= 1e-15) & (t > 0.0) & (s >= 0.0) & (s <= 1.0)
    arcs = graph.arc_disc >= 0
    c, r = disc_arrays(graph.discs)
    k = graph.arc_disc[arcs]
    wc = origin - c[k]
    b = wc @ u
    term = b * b - (np.sum(wc * wc, axis=1) - r[k] ** 2)
    root = np.sqrt(np.maximum(term, 0.0))
    on_arc = np.zeros(len(k), dtype=bool)
    for t_hit in (-b - root, -b + root):
        hit = wc + t_hit[:, None] * u
        angle = np.arctan2(hit[:, 1], hit[:, 0])
        within = (angle - graph.arc_start[arcs]) % _TWO_PI <= graph.arc_sweep[arcs]
        on_arc |= (term >= 0) & (t_hit > 0.0) & within
    hits[arcs] = on_arc
    result: BoolArray = hits
    return result


def detour_alternatives(
    start_xy_m: Point,
    goal_xy_m: Point,
    discs: Sequence[Disc],
    max_paths: int = 8,
    max_forced: int = 5,
    bounds: Bounds | None = None,
) -> list[DetourPath]:
    """Distinct start-goal routes outside every disc (and inside `bounds`, the map, when
    given), shortest first (the first is the bound).

    The `max_forced` discs nearest the start-goal segment are each forced to be passed on the left
    or on the right (2**max_forced combinations); each combination's shortest path is a candidate.
    Duplicates (`same_route`) are dropped; at most `max_paths` are returned.
    """
    if max_paths < 1:
        raise ValueError("max_paths: must be >= 1")
    start, goal = np.asarray(start_xy_m, dtype=float), np.asarray(goal_xy_m, dtype=float)
    check_endpoints(start, goal, discs, bounds)
    graph = build_graph(start, goal, discs, bounds)
    every = np.ones(len(graph.weight), dtype=bool)
    best_len, best_line = solve(graph, every)
    if math.isinf(best_len):
        return []
    found = [DetourPath(best_len, best_line)]
    axis = goal - start
    norm = float(np.hypot(*axis))
    left = np.array([-axis[1], axis[0]]) / norm if norm > 0 else np.array([0.0, 1.0])
    c, r = disc_arrays(discs)
    gaps = _segments_gap(c, start, goal) - r
    forced = [int(k) for k in np.argsort(gaps, kind="stable")[:max_forced]]
    crossing = {
        (k, side): _ray_crossings(graph, c[k], side * left) for k in forced for side in (-1, 1)
    }
    for sides in itertools.product((-1, 1), repeat=len(forced)):
        # passing disc k on `side` means never crossing its ray towards the other side
        allowed = every.copy()
        for k, side in zip(forced, sides, strict=True):
            allowed &= ~crossing[(k, -side)]
        length, line = solve(graph, allowed)
        if math.isinf(length):
            continue
        candidate = DetourPath(length, line, tuple(zip(forced, sides, strict=True)))
        if not any(same_route(candidate, p) for p in found):
            found.append(candidate)
    found.sort(key=lambda p: p.length_m)
    return found[:max_paths]


def _segments_gap(c: FloatArray, p: FloatArray, q: FloatArray) -> FloatArray:
    """(K,) distances from the centres c (K, 2) to the segment p-q."""
    return point_segment_distance(
        np.asarray(p[0]), np.asarray(p[1]), np.asarray(q[0]), np.asarray(q[1]), c[:, 0], c[:, 1]
    )


def _resampled(polyline_m: FloatArray, count: int) -> FloatArray:
    arc = cumulative_arc_length(polyline_m)
    return points_at_arc_length(polyline_m[:, :2], arc, np.linspace(0.0, arc[-1], count))


def same_route(a: DetourPath, b: DetourPath, tolerance: float = 1e-3) -> bool:
    """True when two routes have the same length and geometry (to `tolerance` x length)."""
    scale = max(a.length_m, b.length_m)
    if abs(a.length_m - b.length_m) > tolerance * scale:
        return False
    gap = np.linalg.norm(_resampled(a.polyline_m, 64) - _resampled(b.polyline_m, 64), axis=1)
    return bool(gap.max() <= tolerance * scale)
