"""Shortest horizontal path around the inflated threat discs: the planner's quality bound.

Every threat k is a vertical cylinder of radius R_k; with the UAV diameter D its collision zone is
the disc of radius R_k + D around the threat's axis. No feasible path can enter a collision zone,
so the shortest *horizontal* path from start to goal that stays outside every disc is a lower bound
on the horizontal projection, and hence on the 3-D length, of every feasible path.

The graph is exact (a tangent visibility graph): nodes are start, goal and the tangent points of
the lines start-disc, disc-goal and disc-disc (outer and inner bitangents); edges are the tangent
segments that do not cut any disc, and the arcs between consecutive tangent points on one circle
that do not run inside another disc. Dijkstra (scipy) gives the exact shortest length. Everything
is vectorised over points, segments and discs (100 threats take well under a second).

Which threats are discs (threats with a finite top may be overflown) is decided by
`gcs_planner.planning.seeding.problem_discs`.

The map: with `bounds` (the terrain's rectangle) the path must stay inside it too. The rectangle
is convex, so a taut path never bends at its edges: it is enough to drop the tangent points
outside it and the arcs that leave it (the part of a circle beyond an edge is one angular
interval, like the part inside another disc). A wall of discs from edge to edge then has no path
(length inf) instead of one round its end outside the map. Detour alternatives are in `detours`.

Pure numpy/scipy, no I/O. Points are `(x_m, y_m)` in the local frame.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from gcs_planner.planning.geometry import point_segment_distance

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]
Point = Sequence[float] | FloatArray  # (x_m, y_m)
Bounds = tuple[float, float, float, float]  # x_min_m, y_min_m, x_max_m, y_max_m

_EPS_REL = 1e-9
_ARC_STEP_RAD = math.radians(2.0)
_TWO_PI = 2.0 * math.pi
_CHUNK = 4096


@dataclass(frozen=True)
class Disc:
    """A collision zone: centre and radius (threat radius + UAV diameter), metres."""

    x_m: float
    y_m: float
    radius_m: float


@dataclass(frozen=True)
class DetourPath:
    """A start-goal route outside every disc.

    `polyline_m` is `(M, 2)`: arcs are drawn as circumscribed polygons (edges tangent to the
    circle), so the polyline never enters a disc and is at most ~0.02 % longer than `length_m`.
    `sides` holds (disc index, side) for the forced discs: -1 passed on its right, +1 on its left.
    """

    length_m: float
    polyline_m: FloatArray
    sides: tuple[tuple[int, int], ...] = ()


def drop_contained(discs: Sequence[Disc]) -> list[Disc]:
    """The discs not inside (or equal to) another one: the same free space, fewer obstacles."""
    if not discs:
        return []
    c, r = disc_arrays(discs)
    dist = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    inside = dist + r[:, None] <= r[None, :]  # [i, j]: disc i inside disc j
    same = inside & inside.T  # equal (to rounding): keep the first of them
    order = np.arange(len(discs))
    drop = (inside & ~same) | (same & (order[None, :] < order[:, None]))
    np.fill_diagonal(drop, False)
    gone = np.asarray(drop.any(axis=1), dtype=bool)
    return [disc for index, disc in enumerate(discs) if not gone[index]]


def disc_arrays(discs: Sequence[Disc]) -> tuple[FloatArray, FloatArray]:
    centres = np.array([[d.x_m, d.y_m] for d in discs], dtype=float).reshape(-1, 2)
    radii = np.array([d.radius_m for d in discs], dtype=float)
    return centres, radii


def _segments_clear(p: FloatArray, q: FloatArray, c: FloatArray, r: FloatArray) -> BoolArray:
    """(S,) mask: segment p[s]-q[s] does not enter the interior of any disc (c (K, 2), r (K,))."""
    ok = np.ones(len(p), dtype=bool)
    for lo in range(0, len(p), _CHUNK):
        a, b = p[lo : lo + _CHUNK, None, :], q[lo : lo + _CHUNK, None, :]
        gap = point_segment_distance(a[..., 0], a[..., 1], b[..., 0], b[..., 1], c[:, 0], c[:, 1])
        ok[lo : lo + _CHUNK] = ~np.any(gap < r * (1.0 - _EPS_REL) - 1e-9, axis=1)
    return ok


@dataclass
class VisibilityGraph:
    """Nodes `points` (P, 2); edges a-b with weight, and for arcs (disc >= 0) start and sweep."""

    discs: list[Disc]
    bounds: Bounds | None
    points: FloatArray
    edge_a: IntArray
    edge_b: IntArray
    weight: FloatArray
    arc_disc: IntArray  # -1 for a straight segment
    arc_start: FloatArray
    arc_sweep: FloatArray
    key: IntArray  # min(a, b) * P + max(a, b), ascending, unique


def _tangent_candidates(
    start: FloatArray, goal: FloatArray, c: FloatArray, r: FloatArray
) -> tuple[IntArray, FloatArray, IntArray, IntArray]:
    """Tangent points (disc, angle) and candidate segments (node a, node b); nodes 0/1 are the
    start and goal, node 2 + i is tangent point i."""
    disc_idx: list[IntArray] = []
    angles: list[FloatArray] = []
    seg_a: list[IntArray] = []
    seg_b: list[IntArray] = []
    count = 2

    def add(disc: IntArray, angle: FloatArray) -> IntArray:
        nonlocal count
        disc_idx.append(disc)
        angles.append(angle)
        ids = np.arange(count, count + len(disc))
        count += len(disc)
        return ids

    for end, point in enumerate((start, goal)):
        dist = np.hypot(point[0] - c[:, 0], point[1] - c[:, 1])
        seen = np.flatnonzero(dist > r)
        base = np.arctan2(point[1] - c[seen, 1], point[0] - c[seen, 0])
        half = np.arccos(r[seen] / dist[seen])
        for sign in (1.0, -1.0):
            ids = add(seen, base + sign * half)
            seg_a.append(np.full(len(ids), end))
            seg_b.append(ids)
    i, j = np.triu_indices(len(r), k=1)
    dist = np.hypot(c[j, 0] - c[i, 0], c[j, 1] - c[i, 1])
    base = np.arctan2(c[j, 1] - c[i, 1], c[j, 0] - c[i, 0])
    outer = dist > np.abs(r[i] - r[j])
    inner = dist > r[i] + r[j]
    for mask, ratio, flip in (
        (outer, (r[i] - r[j]) / np.where(outer, dist, 1.0), 0.0),
        (inner, (r[i] + r[j]) / np.where(inner, dist, 1.0), math.pi),
    ):
        half = np.arccos(np.clip(ratio[mask], -1.0, 1.0))
        for sign in (1.0, -1.0):
            angle = base[mask] + sign * half
            seg_a.append(add(i[mask], angle))
            seg_b.append(add(j[mask], angle + flip))
    seg_a.append(np.array([0]))
    seg_b.append(np.array([1]))
    return (
        np.concatenate(disc_idx).astype(np.intp),
        np.concatenate(angles) % _TWO_PI,
        np.concatenate(seg_a).astype(np.intp),
        np.concatenate(seg_b).astype(np.intp),
    )


def _outside_intervals(
    c: FloatArray, r: FloatArray, bounds: Bounds | None
) -> tuple[FloatArray, FloatArray]:
    """Per disc and map edge (K, 4): the centre angle and half-width of the part of the circle
    beyond the edge (half-width -1 where the circle stays inside it)."""
    if bounds is None:
        return np.zeros((len(r), 0)), np.zeros((len(r), 0))
    x_min, y_min, x_max, y_max = bounds
    room = np.column_stack([x_max - c[:, 0], y_max - c[:, 1], c[:, 0] - x_min, c[:, 1] - y_min])
    ratio = room / np.maximum(r, 1e-300)[:, None]
    half = np.where(ratio < 1.0, np.arccos(np.clip(ratio, -1.0, 1.0)), -1.0)
    centre = np.broadcast_to(np.array([0.0, 0.5, 1.0, 1.5]) * math.pi, half.shape)
    return centre, half


def _arcs(
    disc_of: IntArray,
    angle_of: FloatArray,
    valid: BoolArray,
    c: FloatArray,
    r: FloatArray,
    bounds: Bounds | None,
) -> tuple[IntArray, IntArray, IntArray, FloatArray, FloatArray]:
    """Arcs between consecutive valid tangent points on each circle, outside the other discs
    and inside the map."""
    out_a, out_b, out_k, out_s, out_w = [], [], [], [], []
    dist = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    edge_centre, edge_half = _outside_intervals(c, r, bounds)
    for k in range(len(r)):
        ids = np.flatnonzero(valid & (disc_of == k)) + 2
        if len(ids) < 2:
            continue
        order = np.argsort(angle_of[ids - 2], kind="stable")
        ids = ids[order]
        start = angle_of[ids - 2]
        nxt = np.roll(ids, -1)
        sweep = (angle_of[nxt - 2] - start) % _TWO_PI
        others = np.flatnonzero((dist[k] < r[k] + r) & (dist[k] > np.abs(r[k] - r)))
        free = np.ones(len(ids), dtype=bool)
        d = dist[k, others]
        half = np.arccos(np.clip((d**2 + r[k] ** 2 - r[others] ** 2) / (2 * d * r[k]), -1, 1))
        centre = np.arctan2(c[others, 1] - c[k, 1], c[others, 0] - c[k, 0])
        beyond = edge_half[k] >= 0.0
        half = np.concatenate([half, edge_half[k][beyond]])
        centre = np.concatenate([centre, edge_centre[k][beyond]])
        if len(half):
            lo = (centre[None, :] - half[None, :] - start[:, None]) % _TWO_PI
            free = ~np.any((lo < sweep[:, None]) | (lo + 2 * half[None, :] > _TWO_PI), axis=1)
        out_a.append(ids[free])
        out_b.append(nxt[free])
        out_k.append(np.full(int(free.sum()), k))
        out_s.append(start[free])
        out_w.append(sweep[free])
    if not out_a:
        empty_i, empty_f = np.zeros(0, dtype=np.intp), np.zeros(0)
        return empty_i, empty_i, empty_i, empty_f, empty_f
    cat = np.concatenate
    return cat(out_a), cat(out_b), cat(out_k).astype(np.intp), cat(out_s), cat(out_w)


def _inside(points: FloatArray, bounds: Bounds | None) -> BoolArray:
    """(P,) mask: the points lie in the map (to rounding)."""
    if bounds is None:
        return np.ones(len(points), dtype=bool)
    x_min, y_min, x_max, y_max = bounds
    slack = 1e-9 * max(x_max - x_min, y_max - y_min, 1.0)
    result: BoolArray = (
        (points[:, 0] >= x_min - slack)
        & (points[:, 0] <= x_max + slack)
        & (points[:, 1] >= y_min - slack)
        & (points[:, 1] <= y_max + slack)
    )
    return result


def build_graph(
    start: FloatArray, goal: FloatArray, all_discs: Sequence[Disc], bounds: Bounds | None = None
) -> VisibilityGraph:
    discs = drop_contained(all_discs)
    c, r = disc_arrays(discs)
    disc_of, angle_of, seg_a, seg_b = _tangent_candidates(start, goal, c, r)
    tangent = c[disc_of] + r[disc_of, None] * np.column_stack([np.cos(angle_of), np.sin(angle_of)])
    points = np.vstack([start, goal, tangent])
    valid = np.ones(len(disc_of), dtype=bool)
    for lo in range(0, len(disc_of), _CHUNK):
        part = tangent[lo : lo + _CHUNK, None, :]
        inside = np.linalg.norm(part - c, axis=-1) < r * (1.0 - _EPS_REL)
        inside[np.arange(inside.shape[0]), disc_of[lo : lo + _CHUNK]] = False
        valid[lo : lo + _CHUNK] = ~inside.any(axis=1)
    valid &= _inside(tangent, bounds)
    node_ok = np.concatenate([[True, True], valid])
    keep = node_ok[seg_a] & node_ok[seg_b]
    seg_a, seg_b = seg_a[keep], seg_b[keep]
    clear = _segments_clear(points[seg_a], points[seg_b], c, r)
    seg_a, seg_b = seg_a[clear], seg_b[clear]
    arc_a, arc_b, arc_k, arc_s, arc_w = _arcs(disc_of, angle_of, valid, c, r, bounds)
    n_seg = len(seg_a)
    edge_a, edge_b = np.concatenate([seg_a, arc_a]), np.concatenate([seg_b, arc_b])
    weight = np.concatenate(
        [np.linalg.norm(points[seg_b] - points[seg_a], axis=1), r[arc_k] * arc_w]
    )
    # keep the lightest edge between each pair of nodes, sorted by the pair's key
    key = np.minimum(edge_a, edge_b) * len(points) + np.maximum(edge_a, edge_b)
    order = np.lexsort((weight, key))
    first = order[np.concatenate([[True], key[order][1:] != key[order][:-1]])[: len(order)]]
    return VisibilityGraph(
        discs=discs,
        bounds=bounds,
        points=points,
        edge_a=edge_a[first],
        edge_b=edge_b[first],
        weight=weight[first],
        arc_disc=np.concatenate([np.full(n_seg, -1, dtype=np.intp), arc_k])[first],
        arc_start=np.concatenate([np.zeros(n_seg), arc_s])[first],
        arc_sweep=np.concatenate([np.zeros(n_seg), arc_w])[first],
        key=key[first],
    )


def _arc_polyline(disc: Disc, start: float, sweep: float, forward: bool) -> FloatArray:
    """Circumscribed polyline of an arc (edges tangent to the circle), ends excluded."""
    n_steps = max(1, math.ceil(sweep / _ARC_STEP_RAD))
    step = sweep / n_steps
    angles = start + step * (np.arange(n_steps) + 0.5)
    radius = disc.radius_m / math.cos(step / 2)
    pts = np.column_stack([disc.x_m + radius * np.cos(angles), disc.y_m + radius * np.sin(angles)])
    return pts if forward else pts[::-1]


def solve(graph: VisibilityGraph, allowed: BoolArray) -> tuple[float, FloatArray]:
    """Dijkstra over the allowed edges; returns (length, polyline (M, 2)), (inf, empty) if none."""
    chosen = np.flatnonzero(allowed)
    n = len(graph.points)
    ca, cb = graph.edge_a[chosen], graph.edge_b[chosen]
    w = graph.weight[chosen] + 1e-12  # explicit, strictly positive weights
    matrix = csr_matrix(
        (np.concatenate([w, w]), (np.concatenate([ca, cb]), np.concatenate([cb, ca]))),
        shape=(n, n),
    )
    dist, pred = dijkstra(matrix, directed=True, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return math.inf, np.empty((0, 2))
    route = [1]
    while route[-1] != 0:
        route.append(int(pred[route[-1]]))
    route.reverse()
    steps = np.array(route)
    step_keys = np.minimum(steps[:-1], steps[1:]) * n + np.maximum(steps[:-1], steps[1:])
    step_edges = chosen[np.searchsorted(graph.key[chosen], step_keys)]
    parts: list[FloatArray] = [graph.points[0][None, :]]
    length = 0.0
    for (u, v), edge in zip(itertools.pairwise(route), step_edges, strict=True):
        length += float(graph.weight[edge])
        k = int(graph.arc_disc[edge])
        if k >= 0 and graph.arc_sweep[edge] > 0.0:
            forward = int(graph.edge_a[edge]) == u
            start, sweep = float(graph.arc_start[edge]), float(graph.arc_sweep[edge])
            parts.append(_arc_polyline(graph.discs[k], start, sweep, forward))
        parts.append(graph.points[v][None, :])
    polyline = np.vstack(parts)
    if graph.bounds is not None:  # circumscribed arc corners may poke out by 0.02 % of r
        x_min, y_min, x_max, y_max = graph.bounds
        polyline[:, 0] = np.clip(polyline[:, 0], x_min, x_max)
        polyline[:, 1] = np.clip(polyline[:, 1], y_min, y_max)
    return length, polyline


def check_endpoints(
    start: FloatArray, goal: FloatArray, discs: Sequence[Disc], bounds: Bounds | None = None
) -> None:
    """ValueError naming the end point that is inside a disc or outside the map."""
    c, r = disc_arrays(discs)
    for name, point in (("start", start), ("goal", goal)):
        if not _inside(point[None, :], bounds)[0]:
            raise ValueError(f"{name}: outside the map")
        if np.any(np.hypot(point[0] - c[:, 0], point[1] - c[:, 1]) < r * (1.0 - _EPS_REL)):
            raise ValueError(f"{name}: inside a collision zone")


def shortest_path(
    start_xy_m: Point, goal_xy_m: Point, discs: Sequence[Disc], bounds: Bounds | None = None
) -> DetourPath:
    """The exact shortest horizontal start-goal path outside every disc and, with `bounds`,
    inside the map (length inf if none)."""
    start, goal = np.asarray(start_xy_m, dtype=float), np.asarray(goal_xy_m, dtype=float)
    check_endpoints(start, goal, discs, bounds)
    graph = build_graph(start, goal, discs, bounds)
    length, polyline = solve(graph, np.ones(len(graph.weight), dtype=bool))
    return DetourPath(length, polyline)


def polyline_length_m(polyline_m: FloatArray) -> float:
    """Length of a polyline `(M, 2)` or `(M, 3)`, metres."""
    return float(np.sum(np.linalg.norm(np.diff(polyline_m, axis=0), axis=1)))
