"""Seeds along the routes of the terrain-aware search (`terrain_search`).

A route's vertices are where it turns or changes its climb; a seed keeps all of them and places
the remaining free nodes on its straight legs (as many per leg as its share of the route's
length), so every segment of the seed is part of a leg that passed the exact check: the seed is
feasible as it stands. The first seed of each route has the extra nodes evenly spaced and the
vertices at mid-window altitudes; the other seeds slide the extra nodes along their legs by a
random fraction of their spacing and pick the vertex altitudes at another share of their
windows (drawn from `rng`). A route with more vertices than free nodes is thinned: the vertex
whose removal leaves the smallest violation goes first, and the seed is then only a guess (the
planner retries with more nodes when the result fails).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.route_legs import band_margin_m, route_altitudes, segments_violation_m
from gcs_planner.planning.terrain_search import TerrainRoute

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def thin_vertices(problem: PlanningProblem, vertices: FloatArray, n_nodes: int) -> FloatArray:
    """(M, 3) route (start .. goal) -> at most `n_nodes` interior vertices, dropping one at a
    time the vertex whose merged leg violates least (exact check)."""
    kept = vertices
    while kept.shape[0] - 2 > n_nodes:
        merged = segments_violation_m(problem, kept[:-2], kept[2:])
        drop = int(np.argmin(merged)) + 1
        kept = np.delete(kept, drop, axis=0)
    return kept


def _extra_per_leg(lengths: FloatArray, extra: int) -> IntArray:
    """Split `extra` nodes over legs in proportion to their lengths (largest remainder)."""
    if extra <= 0:
        return np.zeros(lengths.size, dtype=np.intp)
    share = extra * lengths / max(float(lengths.sum()), 1e-12)
    counts = np.floor(share).astype(np.intp)
    left = extra - int(counts.sum())
    counts[np.argsort(-(share - counts), kind="stable")[:left]] += 1
    return counts


def route_nodes(
    problem: PlanningProblem,
    route: TerrainRoute,
    n_nodes: int,
    phase: float = 0.0,
    prefer: float = 0.5,
) -> FloatArray:
    """(n_nodes, 3) free nodes [x, y, alt_amsl] along `route`: its interior vertices (altitudes
    at `prefer` of their windows when that is possible, else the route's own) and extra nodes
    on its legs, shifted by `phase` (|phase| < 0.5) of their spacing."""
    vertices = route.nodes_m
    if prefer != 0.5:
        z = route_altitudes(
            problem,
            vertices[:, :2],
            route.low_m,
            route.high_m,
            prefer,
            end_slack_m=band_margin_m(problem),
        )
        if z is not None:
            vertices = np.column_stack([vertices[:, :2], z])
    if vertices.shape[0] - 2 > n_nodes:
        vertices = thin_vertices(problem, vertices, n_nodes)
    legs = np.diff(vertices, axis=0)
    counts = _extra_per_leg(np.hypot(legs[:, 0], legs[:, 1]), n_nodes - (vertices.shape[0] - 2))
    nodes: list[FloatArray] = []
    for index, count in enumerate(counts):
        if index > 0:
            nodes.append(vertices[index][None, :])
        if count:
            share = (np.arange(1, count + 1) + phase) / (count + 1)
            nodes.append(vertices[index] + np.clip(share, 0.0, 1.0)[:, None] * legs[index])
    result: FloatArray = np.vstack(nodes) if nodes else np.zeros((0, 3))
    return result


def terrain_seed_positions(
    problem: PlanningProblem,
    routes: list[TerrainRoute],
    n_nodes: int,
    count: int,
    rng: np.random.Generator,
) -> FloatArray:
    """(count, 3 n_nodes) particles ([x, y, h_agl] per node) round-robin over `routes`
    (non-empty), the first seed of each route exact, the others varied (draws from `rng`)."""
    particles = np.empty((count, n_nodes, 3))
    for index in range(count):
        route = routes[index % len(routes)]
        if index < len(routes):
            nodes = route_nodes(problem, route, n_nodes)
        else:
            phase, prefer = rng.uniform(-0.4, 0.4), rng.uniform(0.3, 0.7)
            nodes = route_nodes(problem, route, n_nodes, phase, prefer)
        particles[index] = nodes
    ground = problem.terrain.height_at(particles[..., 0], particles[..., 1])
    particles[..., 2] = np.clip(particles[..., 2] - ground, problem.min_agl_m, problem.max_agl_m)
    result: FloatArray = particles.reshape(count, 3 * n_nodes)
    return result
