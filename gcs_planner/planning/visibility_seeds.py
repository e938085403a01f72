"""Seeds along the detour alternatives of the visibility graph (threats as the obstacles).

`visibility_seed_positions` turns the detour alternatives of `visibility` (the shortest route past
each combination of threat sides) into initial particles, so that part of the swarm starts in
every plausible corridor instead of relying on the random swarm to find the right side of each
threat. Routes go around the danger discs (R + D + S, where the threat cost is zero; every
combination of sides of the nearest four threats), plus the bound's own route around the
collision discs (R + D, which keeps gaps between close threats open). Threats that the AGL band
can overfly get both kinds of routes: over them (the segments crossing their disc are kept above
`top + D`) and around them. Discs are inflated by the sagitta of a chord of one node spacing and
the nodes of any segment still cutting a collision disc are pushed out, so that the straight
segments between resampled nodes stay outside.
Each route is resampled to `n_nodes` nodes evenly by arc length; the first copy of a route is
exact, the others slide all nodes along it by a random fraction of a spacing (over rugged terrain
the node phase decides whether the straight segments can keep the band) and get a small smooth
lateral and AGL jitter. Altitudes: for every segment the band [max ground + min AGL, min ground +
max AGL] is taken over dense samples; each node keeps to the intersection of its two segments'
bands (then every point of the linear segment is inside the AGL band), as flat as the bands allow
(F3 is the standard deviation of the altitudes), with 10-40 % of the band kept free on both
sides: per seed the margin that the planner's own `PathCost` rates best. Then converted to AGL
for the particle layout of `cost`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.bound import (
    collision_discs,
    map_bounds,
    problem_discs,
    threat_tuples,
)
from gcs_planner.planning.cost import PathCost
from gcs_planner.planning.detours import detour_alternatives, same_route
from gcs_planner.planning.geometry import cumulative_arc_length, points_at_arc_length
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.visibility import DetourPath, Disc, shortest_path

FloatArray = NDArray[np.float64]

# shares of the AGL band kept free above and below (spline bulges, the cost's terrain envelope)
_BAND_MARGINS = (0.1, 0.2, 0.3, 0.4)
_SAMPLES_PER_SEGMENT = 48
_MAX_ROUTE_DISCS = 30


def _inflated(discs: list[Disc], grow_m: list[float], problem: PlanningProblem) -> list[Disc]:
    """Each disc grown by its `grow_m`, but never so far as to swallow the start or the goal."""
    grown: list[Disc] = []
    for disc, extra_m in zip(discs, grow_m, strict=True):
        radius = disc.radius_m + extra_m
        for point in (problem.start_m, problem.goal_m):
            radius = min(radius, math.hypot(point[0] - disc.x_m, point[1] - disc.y_m) - 1.0)
        grown.append(Disc(disc.x_m, disc.y_m, max(radius, disc.radius_m)))
    return grown


def _routes(
    problem: PlanningProblem, base: list[Disc], n_nodes: int, max_routes: int
) -> list[DetourPath]:
    """Detour alternatives around `base` (the collision discs), shortest first. With many
    threats only the `_MAX_ROUTE_DISCS` nearest the start-goal line shape the routes (seeds are
    guesses; the segments are still cleared of every disc), which keeps seeding near 0.1 s."""
    start, goal = problem.start_m[:2], problem.goal_m[:2]
    if len(base) > _MAX_ROUTE_DISCS:
        axis = goal - start
        t = [
            np.clip(np.dot([d.x_m, d.y_m] - start, axis) / max(axis @ axis, 1e-9), 0, 1)
            for d in base
        ]
        gaps = [
            math.dist((d.x_m, d.y_m), start + u * axis) - d.radius_m
            for d, u in zip(base, t, strict=True)
        ]
        base = [base[i] for i in np.argsort(gaps, kind="stable")[:_MAX_ROUTE_DISCS]]
    bounds = map_bounds(problem)
    first = shortest_path(start, goal, base, bounds)
    if math.isinf(first.length_m):
        return []
    spacing_m = first.length_m / (n_nodes + 1)
    grow_m = [
        problem.danger_margin_m
        + 1.0
        + spacing_m**2 / (8.0 * (d.radius_m + problem.danger_margin_m))
        for d in base
    ]
    routes = detour_alternatives(
        start,
        goal,
        _inflated(base, grow_m, problem),
        max_paths=max_routes,
        max_forced=4,
        bounds=bounds,
    )
    # the bound's own route keeps gaps between close threats open (chords are cleared later)
    if not any(same_route(first, r, 0.01) for r in routes):
        routes.append(first)
    routes.sort(key=lambda r: r.length_m)
    return routes[:max_routes]


def resample_by_arc_length(polyline_m: FloatArray, n_nodes: int, shift: float = 0.0) -> FloatArray:
    """(M, 2) polyline -> (n_nodes, 2) interior points evenly spaced by arc length (ends out),
    all moved by `shift` (|shift| < 1) node spacings along the polyline."""
    arc = cumulative_arc_length(polyline_m)
    at = arc[-1] * (np.arange(1, n_nodes + 1) + shift) / (n_nodes + 1)
    return points_at_arc_length(polyline_m[:, :2], arc, at)


def _segment_ground(
    problem: PlanningProblem, xy: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Along each straight segment of start, (P, n, 2) nodes, goal: the highest and lowest
    ground (dense bilinear samples) and the altitude needed to overfly the finite-top threats
    whose collision disc it crosses (-inf if none): three (P, n + 1) arrays."""
    count = xy.shape[0]
    start = np.broadcast_to(problem.start_m[:2], (count, 1, 2))
    goal = np.broadcast_to(problem.goal_m[:2], (count, 1, 2))
    chain = np.concatenate([start, xy, goal], axis=1)
    t = np.linspace(0.0, 1.0, _SAMPLES_PER_SEGMENT)[:, None]
    a, b = chain[:, :-1, None, :], chain[:, 1:, None, :]
    points = a + (b - a) * t  # (P, n + 1, S, 2)
    ground = problem.terrain.height_at(points[..., 0], points[..., 1])
    overfly = np.full(ground.shape[:2], -np.inf)
    for k in np.flatnonzero(np.isfinite(problem.threat_top_m)):
        centre = np.array([problem.threat_x_m[k], problem.threat_y_m[k]])
        gap = np.linalg.norm(points - centre, axis=-1).min(axis=-1)
        need = problem.clear_above_m[k] + 1.0
        overfly = np.where(
            gap < problem.collision_radius_m[k] + 1.0, np.maximum(overfly, need), overfly
        )
    return ground.max(axis=-1), ground.min(axis=-1), overfly


def _altitudes(
    problem: PlanningProblem,
    ground: tuple[FloatArray, FloatArray, FloatArray],
    margin: float,
) -> FloatArray:
    """(P, n) node altitudes AMSL from `_segment_ground`'s per-segment figures, keeping `margin`
    (a share of the band) free above and below and overflying the threats in the way."""
    high, low, overfly = ground
    band_m = problem.max_agl_m - problem.min_agl_m
    seg_lo = np.maximum(high + problem.min_agl_m + margin * band_m, overfly)
    seg_hi = low + problem.max_agl_m - margin * band_m
    lo = np.maximum(seg_lo[:, :-1], seg_lo[:, 1:])
    hi = np.minimum(seg_hi[:, :-1], seg_hi[:, 1:])
    # where no altitude keeps both segments in the band, split the worst violation evenly
    mid = 0.5 * (lo + hi)
    empty = lo > hi
    lo, hi = np.where(empty, mid, lo), np.where(empty, mid, hi)
    level = np.median(0.5 * (lo + hi), axis=1, keepdims=True)
    fits = lo.max(axis=1, keepdims=True) <= hi.min(axis=1, keepdims=True)
    level = np.where(
        fits, np.clip(level, lo.max(axis=1, keepdims=True), hi.min(axis=1, keepdims=True)), level
    )
    z = np.clip(np.broadcast_to(level, lo.shape), lo, hi)
    first = np.full((lo.shape[0], 1), problem.start_m[2])
    last = np.full((lo.shape[0], 1), problem.goal_m[2])
    for _ in range(20):  # relax towards neighbours: fewer climb-angle changes
        padded = np.concatenate([first, z, last], axis=1)
        z = np.clip(0.5 * z + 0.25 * (padded[:, :-2] + padded[:, 2:]), lo, hi)
    result: FloatArray = z
    return result


def _clear_chords(
    problem: PlanningProblem, xy: FloatArray, discs: list[Disc], rounds: int = 12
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
        # next to the fixed start (goal) only one end moves: the closest point, at t from the
        # start, moves t (1 - t) times as far, so that end moves 1 / t (1 / (1 - t)) as much
        lever = np.ones_like(t)
        lever[:, 0] = 1.0 / np.maximum(t[:, 0], 0.25)
        lever[:, -1] = 1.0 / np.maximum(1.0 - t[:, -1], 0.25)
        total = (push * lever[..., None]).sum(axis=2)  # (P, segments, 2)
        xy = xy + total[:, :-1] + total[:, 1:]  # node i ends segment i, starts segment i + 1
    return xy


def _chord_deficit_m(problem: PlanningProblem, xy: FloatArray, discs: list[Disc]) -> FloatArray:
    """(P,) how deep the straight segments start-(P, n, 2) nodes-goal cut into `discs` (m)."""
    if not discs:
        return np.zeros(xy.shape[0])
    count = xy.shape[0]
    ends = [np.broadcast_to(p[:2], (count, 1, 2)) for p in (problem.start_m, problem.goal_m)]
    chain = np.concatenate([ends[0], xy, ends[1]], axis=1)
    a, b = chain[:, :-1, None, :], chain[:, 1:, None, :]
    centres = np.array([[d.x_m, d.y_m] for d in discs])
    d = b - a
    t = np.clip(
        np.sum((centres - a) * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-12), 0, 1
    )
    gap = np.linalg.norm(a + t[..., None] * d - centres, axis=-1)
    deficit = np.array([disc.radius_m for disc in discs]) - gap
    result: FloatArray = np.maximum(deficit, 0.0).max(axis=(1, 2))
    return result


def _route_nodes(
    problem: PlanningProblem, routes: list[DetourPath], n_nodes: int, discs: list[Disc]
) -> FloatArray:
    """(R, n, 2) nodes of each route, resampled and with every segment cleared of the discs."""
    xy = np.stack([resample_by_arc_length(r.polyline_m, n_nodes) for r in routes])
    return _clear_chords(problem, xy, discs)


def _pick_altitudes(problem: PlanningProblem, xy: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(P, n) altitudes for the (P, n, 2) nodes: per path, the band margin whose particle the
    planner's own cost (`PathCost`, default settings) rates lowest, so that a seed that the
    cost's conservative terrain envelope would flag is replaced by a better-centred one; also the
    chosen particles' violation (P,) as the cost sees it."""
    ground = _segment_ground(problem, xy)
    candidates = np.stack([_altitudes(problem, ground, m) for m in _BAND_MARGINS])  # (M, P, n)
    count, n_nodes = xy.shape[0], xy.shape[1]
    at_nodes = problem.terrain.height_at(xy[..., 0], xy[..., 1])
    agl = np.clip(candidates - at_nodes, problem.min_agl_m, problem.max_agl_m)
    particles = np.concatenate(
        [np.broadcast_to(xy, (len(_BAND_MARGINS), count, n_nodes, 2)), agl[..., None]], axis=-1
    ).reshape(len(_BAND_MARGINS) * count, 3 * n_nodes)
    terms = PathCost(problem, n_nodes).breakdown(particles)
    best = np.argmin(terms.total.reshape(len(_BAND_MARGINS), count), axis=0)
    violation = terms.violation.reshape(len(_BAND_MARGINS), count)[best, np.arange(count)]
    result: FloatArray = candidates[best, np.arange(count)]
    return result, violation


def visibility_seed_positions(
    problem: PlanningProblem, n_nodes: int, n_paths: int, rng: np.random.Generator
) -> FloatArray:
    """`n_paths` particles `(n_paths, 3 * n_nodes)` in the layout of `cost` ([x, y, h_agl] per
    node) along the detour alternatives, shortest routes first and round-robin; the first copy
    of each route is exact, the others are shifted along it and get a small smooth lateral and
    AGL jitter. Every draw comes from `rng`."""
    if n_nodes < 1:
        raise ValueError("n_nodes: must be at least 1")
    if n_paths < 0:
        raise ValueError("n_paths: must be >= 0")
    if n_paths == 0:
        return np.zeros((0, 3 * n_nodes))
    terrain = problem.terrain
    # routes over the threats the band can overfly (at their altitude), and around them all
    ends = (problem.start_m, problem.goal_m)
    collision = problem_discs(problem)
    every = [  # a threat over the start or the goal can only be overflown
        d
        for d in collision_discs(threat_tuples(problem), problem.diameter_m)
        if all(math.hypot(p[0] - d.x_m, p[1] - d.y_m) >= d.radius_m for p in ends)
    ]
    routes = _routes(problem, collision, n_nodes, max_routes=min(n_paths, 8))
    if len(every) > len(collision):
        around = _routes(problem, every, n_nodes, max_routes=min(n_paths, 8))
        merged = [r for pair in itertools.zip_longest(routes, around) for r in pair if r]
        routes = merged[: min(n_paths, 8)]
    if not routes:  # walled in: the straight line is as good a guess as any
        line = np.vstack([problem.start_m[:2], problem.goal_m[:2]])
        routes = [DetourPath(float(np.linalg.norm(line[1] - line[0])), line)]
    base_xy = _route_nodes(problem, routes, n_nodes, collision)
    pick = np.arange(n_paths) % len(routes)
    xy = base_xy[pick].copy()
    jittered = np.flatnonzero(np.arange(n_paths) >= len(routes))
    for index in jittered:  # slide the nodes along their route: other phases
        shift = rng.uniform(-0.4, 0.4)
        xy[index] = resample_by_arc_length(routes[pick[index]].polyline_m, n_nodes, shift)
    envelope = np.sin(np.pi * np.arange(1, n_nodes + 1) / (n_nodes + 1))
    if len(jittered):
        lengths = np.array([r.length_m for r in routes])[pick[jittered]]
        if n_nodes > 1:
            direction = np.gradient(xy[jittered], axis=1)
        else:  # one node: sideways means across the start-goal line
            direction = np.broadcast_to(
                problem.goal_m[:2] - problem.start_m[:2], xy[jittered].shape
            )
        normal = np.stack([-direction[..., 1], direction[..., 0]], axis=-1)
        normal /= np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-12)
        lateral = rng.normal(0.0, 0.05, len(jittered)) * lengths / (n_nodes + 1)
        xy[jittered] += normal * (lateral[:, None] * envelope)[..., None]
        xy[jittered] = _clear_chords(problem, xy[jittered], collision)
        stuck = jittered[_chord_deficit_m(problem, xy[jittered], collision) > 1.0]
        xy[stuck] = base_xy[pick[stuck]]  # jitter that cannot be cleared: the exact copy
    xy[..., 0] = np.clip(xy[..., 0], 0.0, terrain.width_m)
    xy[..., 1] = np.clip(xy[..., 1], 0.0, terrain.height_m)
    z, _ = _pick_altitudes(problem, xy)
    if len(jittered):
        band_m = problem.max_agl_m - problem.min_agl_m
        z[jittered] += rng.normal(0.0, 0.02 * band_m, (len(jittered), 1)) * envelope
        overfly = _segment_ground(problem, xy)[2]  # never jitter below an overflown threat's top
        z = np.maximum(z, np.maximum(overfly[:, :-1], overfly[:, 1:]))
    agl = z - terrain.height_at(xy[..., 0], xy[..., 1])
    out = np.concatenate([xy, np.clip(agl, problem.min_agl_m, problem.max_agl_m)[..., None]], -1)
    result: FloatArray = out.reshape(n_paths, 3 * n_nodes)
    return result
