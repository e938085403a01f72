"""Coarse-search seeding for the product's IPSO, and the visibility bound of a problem.

`coarse_seed_positions` turns the detour alternatives of `visibility` (the shortest route past
each combination of threat sides) into initial particles, so that part of the swarm starts in
every plausible corridor instead of relying on the random swarm to find the right side of each
threat. Routes go around the danger discs (R + D + S, where the threat cost is zero; every
combination of sides of the nearest four threats), plus the bound's own route around the
collision discs (R + D, which keeps gaps between close threats open). Discs are inflated by the
sagitta of a chord of one node spacing and the nodes of any segment still cutting a collision
disc are pushed out, so that the straight segments between resampled nodes stay outside.
Each route is resampled to `n_nodes` nodes evenly by arc length.
Altitudes: for every segment the band [max ground + min AGL, min ground + max AGL] is taken over
dense samples; each node keeps to the intersection of its two segments' bands (then every point
of the linear segment is inside the AGL band), as flat as the bands allow (F3 is the standard
deviation of the altitudes), then converted to AGL for the particle layout of `cost`.

`problem_bound` is the quality bound: the exact shortest horizontal path outside every collision
disc that cannot be overflown (see `visibility`); no feasible path is shorter.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.terrain import Terrain
from gcs_planner.planning.visibility import (
    DetourPath,
    Disc,
    collision_discs,
    detour_alternatives,
    same_route,
    shortest_path,
)

FloatArray = NDArray[np.float64]

_BAND_MARGIN = 0.1  # share of the AGL band kept free above and below, for the spline's bulges
_SAMPLES_PER_SEGMENT = 48


def overfly_ceilings_amsl_m(problem: PlanningProblem) -> list[float]:
    """Per threat: the highest altitude the AGL band allows anywhere over its collision disc.

    Grid cells within one cell diagonal of the disc count (a bilinear height never exceeds its
    cells), so the ceiling is never too low and the bound never too high.
    """
    terrain = problem.terrain
    grid = terrain.elevation_m
    xs = np.arange(terrain.cols) * terrain.cell_x_m
    ys = (terrain.rows - 1 - np.arange(terrain.rows)) * terrain.cell_y_m
    reach_m = math.hypot(terrain.cell_x_m, terrain.cell_y_m)
    ceilings: list[float] = []
    for x_m, y_m, radius_m in zip(
        problem.threat_x_m, problem.threat_y_m, problem.collision_radius_m, strict=True
    ):
        r = float(radius_m) + reach_m
        cols, rows = np.abs(xs - x_m) <= r, np.abs(ys - y_m) <= r
        if not cols.any() or not rows.any():
            ceilings.append(-math.inf)  # the disc is off the grid: never flown over
            continue
        inside = (xs[cols][None, :] - x_m) ** 2 + (ys[rows][:, None] - y_m) ** 2 <= r * r
        sub = grid[np.ix_(rows, cols)]
        top = float(sub[inside].max()) if inside.any() else float(sub.max())
        ceilings.append(top + problem.max_agl_m)
    return ceilings


def _threat_tuples(problem: PlanningProblem) -> list[tuple[float, float, float, float | None]]:
    return [
        (float(x), float(y), float(r), None if math.isinf(top) else float(top))
        for x, y, r, top in zip(
            problem.threat_x_m,
            problem.threat_y_m,
            problem.threat_radius_m,
            problem.threat_top_m,
            strict=True,
        )
    ]


def problem_discs(problem: PlanningProblem) -> list[Disc]:
    """Collision discs (R_k + D) of the threats that the AGL band cannot overfly."""
    return collision_discs(
        _threat_tuples(problem), problem.diameter_m, overfly_ceilings_amsl_m(problem)
    )


def problem_bound(problem: PlanningProblem) -> DetourPath:
    """The shortest horizontal start-goal path outside every collision disc (a lower bound)."""
    return shortest_path(problem.start_m[:2], problem.goal_m[:2], problem_discs(problem))


def _inflated(discs: list[Disc], extra_m: float, problem: PlanningProblem) -> list[Disc]:
    """Discs grown by `extra_m` (each + its chord sagitta), never so far as to swallow the start
    or the goal."""
    grown: list[Disc] = []
    for disc in discs:
        radius = disc.radius_m + extra_m
        for point in (problem.start_m, problem.goal_m):
            radius = min(radius, math.hypot(point[0] - disc.x_m, point[1] - disc.y_m) - 1.0)
        grown.append(Disc(disc.x_m, disc.y_m, max(radius, disc.radius_m)))
    return grown


def _routes(
    problem: PlanningProblem, base: list[Disc], n_nodes: int, max_routes: int
) -> list[DetourPath]:
    """Detour alternatives around `base` (the collision discs), shortest first."""
    start, goal = problem.start_m[:2], problem.goal_m[:2]
    first = shortest_path(start, goal, base)
    if math.isinf(first.length_m):
        return []
    spacing_m = first.length_m / (n_nodes + 1)
    extra_m = problem.danger_margin_m
    discs = [
        Disc(d.x_m, d.y_m, d.radius_m + 1.0 + spacing_m**2 / (8.0 * (d.radius_m + extra_m)))
        for d in base
    ]
    routes = detour_alternatives(
        start, goal, _inflated(discs, extra_m, problem), max_paths=max_routes, max_forced=4
    )
    # the bound's own route keeps gaps between close threats open (chords are cleared later)
    if not any(same_route(first, r, 0.01) for r in routes):
        routes.append(first)
    routes.sort(key=lambda r: r.length_m)
    return routes[:max_routes]


def resample_by_arc_length(polyline_m: FloatArray, n_nodes: int) -> FloatArray:
    """(M, 2) polyline -> (n_nodes, 2) interior points evenly spaced by arc length (ends out)."""
    steps = np.linalg.norm(np.diff(polyline_m, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    at = arc[-1] * np.arange(1, n_nodes + 1) / (n_nodes + 1)
    x = np.interp(at, arc, polyline_m[:, 0])
    return np.column_stack([x, np.interp(at, arc, polyline_m[:, 1])])


def _segment_bands(
    terrain: Terrain, xy: FloatArray, min_agl_m: float, max_agl_m: float
) -> tuple[FloatArray, FloatArray]:
    """Per segment of the (M, 2) chain: the altitude band valid along the whole segment."""
    margin = _BAND_MARGIN * (max_agl_m - min_agl_m)
    t = np.linspace(0.0, 1.0, _SAMPLES_PER_SEGMENT)
    a, b = xy[:-1, None, :], xy[1:, None, :]
    points = a + (b - a) * t[None, :, None]  # (M-1, S, 2)
    ground = terrain.height_at(points[..., 0], points[..., 1])
    return ground.max(axis=1) + min_agl_m + margin, ground.min(axis=1) + max_agl_m - margin


def node_altitudes_amsl(problem: PlanningProblem, nodes_xy: FloatArray) -> FloatArray:
    """(n, 2) nodes -> (n,) altitudes AMSL keeping start, nodes and goal in the AGL band along
    every straight segment where the terrain allows it, as flat as possible; where it does not
    (terrain relief along a segment wider than the band), the middle of the conflicting limits."""
    terrain = problem.terrain
    chain = np.vstack([problem.start_m[:2], nodes_xy, problem.goal_m[:2]])
    seg_lo, seg_hi = _segment_bands(terrain, chain, problem.min_agl_m, problem.max_agl_m)
    lo, hi = np.maximum(seg_lo[:-1], seg_lo[1:]), np.minimum(seg_hi[:-1], seg_hi[1:])
    # where no altitude keeps both segments in the band, split the worst violation evenly
    mid = 0.5 * (lo + hi)
    empty = lo > hi
    lo, hi = np.where(empty, mid, lo), np.where(empty, mid, hi)
    level = float(np.median(0.5 * (lo + hi)))
    if lo.max() <= hi.min():
        level = float(np.clip(level, lo.max(), hi.min()))
    z = np.clip(np.full(len(nodes_xy), level), lo, hi)
    ends = (float(problem.start_m[2]), float(problem.goal_m[2]))
    for _ in range(20):  # relax towards neighbours: fewer climb-angle changes
        padded = np.concatenate([[ends[0]], z, [ends[1]]])
        z = np.clip(0.5 * z + 0.25 * (padded[:-2] + padded[2:]), lo, hi)
    result: FloatArray = z
    return result


def _push_out(xy: FloatArray, discs: list[Disc]) -> FloatArray:
    """(..., n, 2) nodes moved radially out of every disc they are in (jitter can push them in)."""
    for disc in discs:
        centre = np.array([disc.x_m, disc.y_m])
        offset = xy - centre
        dist = np.maximum(np.hypot(offset[..., 0], offset[..., 1]), 1e-9)
        scale = np.where(dist < disc.radius_m, disc.radius_m / dist, 1.0)
        xy = centre + offset * scale[..., None]
    return xy


def _clear_chords(
    problem: PlanningProblem, xy: FloatArray, discs: list[Disc], rounds: int = 6
) -> FloatArray:
    """Move the (P, n, 2) nodes so that the straight segments start-nodes-goal stay out of
    `discs`: the nodes of a segment that cuts a disc are pushed away from its centre by the
    deficit (+ 1 m)."""
    if not discs:
        return xy
    centres = np.array([[d.x_m, d.y_m] for d in discs])
    radii = np.array([d.radius_m for d in discs]) + 1.0
    count = xy.shape[0]
    start = np.broadcast_to(problem.start_m[:2], (count, 1, 2))
    goal = np.broadcast_to(problem.goal_m[:2], (count, 1, 2))
    for _ in range(rounds):
        chain = np.concatenate([start, xy, goal], axis=1)
        a, b = chain[:, :-1, None, :], chain[:, 1:, None, :]
        d = b - a
        dd = np.maximum(np.sum(d * d, axis=-1), 1e-12)
        t = np.clip(np.sum((centres - a) * d, axis=-1) / dd, 0.0, 1.0)
        away = a + t[..., None] * d - centres  # (P, segments, discs, 2)
        gap = np.hypot(away[..., 0], away[..., 1])
        deficit = np.where(gap < radii, radii - gap, 0.0)
        if not deficit.any():
            break
        push = away / np.maximum(gap, 1e-9)[..., None] * deficit[..., None]
        total = push.sum(axis=2)  # (P, segments, 2)
        xy = xy + total[:, :-1] + total[:, 1:]  # node i ends segment i, starts segment i + 1
    return xy


def coarse_seed_positions(
    problem: PlanningProblem, n_nodes: int, n_paths: int, rng: np.random.Generator
) -> FloatArray:
    """`n_paths` particles `(n_paths, 3 * n_nodes)` in the layout of `cost` ([x, y, h_agl] per
    node) along the detour alternatives, shortest routes first and round-robin; the first copy
    of each route is exact, the others get a small smooth lateral and AGL jitter."""
    if n_nodes < 1:
        raise ValueError("n_nodes: must be at least 1")
    if n_paths < 0:
        raise ValueError("n_paths: must be >= 0")
    if n_paths == 0:
        return np.zeros((0, 3 * n_nodes))
    terrain = problem.terrain
    collision = problem_discs(problem)
    routes = _routes(problem, collision, n_nodes, max_routes=min(n_paths, 8))
    if not routes:  # walled in: the straight line is as good a guess as any
        line = np.vstack([problem.start_m[:2], problem.goal_m[:2]])
        routes = [DetourPath(float(np.linalg.norm(line[1] - line[0])), line)]
    spacing_m = routes[0].length_m / (n_nodes + 1)
    keep_out = [
        Disc(d.x_m, d.y_m, d.radius_m + 1.0 + spacing_m**2 / (8.0 * d.radius_m)) for d in collision
    ]
    base_xy = np.stack([resample_by_arc_length(r.polyline_m, n_nodes) for r in routes])
    base_xy = _clear_chords(problem, base_xy, collision)
    base_z = np.stack([node_altitudes_amsl(problem, xy) for xy in base_xy])
    pick = np.arange(n_paths) % len(routes)
    xy, z = base_xy[pick].copy(), base_z[pick].copy()
    jittered = np.arange(n_paths) >= len(routes)
    if jittered.any():
        envelope = np.sin(np.pi * np.arange(1, n_nodes + 1) / (n_nodes + 1))
        lengths = np.array([r.length_m for r in routes])[pick[jittered]]
        direction = np.gradient(xy[jittered], axis=1)
        normal = np.stack([-direction[..., 1], direction[..., 0]], axis=-1)
        normal /= np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-12)
        lateral = rng.normal(0.0, 0.05, jittered.sum()) * lengths / (n_nodes + 1)
        xy[jittered] += normal * (lateral[:, None] * envelope)[..., None]
        band_m = problem.max_agl_m - problem.min_agl_m
        z[jittered] += rng.normal(0.0, 0.03 * band_m, (jittered.sum(), 1)) * envelope
        xy[jittered] = _clear_chords(problem, _push_out(xy[jittered], keep_out), collision)
    xy[..., 0] = np.clip(xy[..., 0], 0.0, terrain.width_m)
    xy[..., 1] = np.clip(xy[..., 1], 0.0, terrain.height_m)
    agl = z - terrain.height_at(xy[..., 0], xy[..., 1])
    out = np.concatenate([xy, np.clip(agl, problem.min_agl_m, problem.max_agl_m)[..., None]], -1)
    result: FloatArray = out.reshape(n_paths, 3 * n_nodes)
    return result
