"""Coarse-search seeding for the product's IPSO: routes around the threats and over the terrain.

`coarse_seed_positions` (a `seeds.SeedSource`) gives the planner its initial particles from two
searches:
- the detour alternatives of the visibility graph round the threats (`visibility_seeds`): exact
  where the terrain is no obstacle, every corridor past the threats, and gaps between threats
  as narrow as the UAV allows;
- the terrain-aware search (`terrain_search`, `terrain_seeds`): a lattice over the DEM lifted to
  a few AGL levels, whose legs pass the exact check, for where the ground is the obstacle
  (canyons, cliffs, spikes, ridges steeper than the band between nodes).
When the visibility graph's shortest route already flies as seeded (every leg passes the exact
check) nothing can be shorter, and the terrain search is skipped. Otherwise, when the terrain
search finds routes, they provide `TERRAIN_SHARE` of the seeds and the detour alternatives the
rest, and the swarm shortens and smooths whichever the paper's cost rates best. Both searches
stay inside the map.

The quality bound (`problem_bound`, `problem_discs`, ...) lives in `bound` and is re-exported
here for its callers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.bound import (
    collision_discs,
    map_bounds,
    overfly_ceilings_amsl_m,
    problem_bound,
    problem_discs,
)
from gcs_planner.planning.cost import CostBreakdown, PathCost, nodes_amsl
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.route_legs import legs_violation_m, segments_violation_m
from gcs_planner.planning.terrain_search import terrain_routes
from gcs_planner.planning.terrain_seeds import terrain_seed_positions
from gcs_planner.planning.visibility_seeds import (
    resample_by_arc_length,
    visibility_seed_positions,
)

FloatArray = NDArray[np.float64]
TERRAIN_SHARE = 0.6  # of the seeds, when the terrain search has routes
_TERRAIN_ROUTES = 3

__all__ = [
    "TERRAIN_SHARE",
    "better_flying_seed",
    "coarse_seed_positions",
    "collision_discs",
    "envelope_rejects_flying_seeds",
    "flies_as_seeded",
    "map_bounds",
    "overfly_ceilings_amsl_m",
    "problem_bound",
    "problem_discs",
    "resample_by_arc_length",
]


def flies_as_seeded(problem: PlanningProblem, particle: FloatArray) -> bool:
    """True when every straight leg start-nodes-goal of the (3n,) particle passes the exact
    check (terrain band, collision zones, climb limits, the map)."""
    nodes = nodes_amsl(problem, particle[None, :])[0]
    polyline = np.vstack([problem.start_m, nodes, problem.goal_m])
    return bool(legs_violation_m(problem, polyline).max() <= 0.0)


def coarse_seed_positions(
    problem: PlanningProblem, n_nodes: int, n_paths: int, rng: np.random.Generator
) -> FloatArray:
    """`n_paths` particles `(n_paths, 3 * n_nodes)` in the layout of `cost` ([x, y, h_agl] per
    node): the terrain search's routes first (when it runs and finds any), then the detour
    alternatives round the threats. Every draw comes from `rng`."""
    around = visibility_seed_positions(problem, n_nodes, n_paths, rng)
    if n_paths == 0 or flies_as_seeded(problem, around[0]):
        return around
    routes = terrain_routes(problem, max_routes=_TERRAIN_ROUTES)
    if not routes:
        return around
    count = max(1, round(TERRAIN_SHARE * n_paths))
    over = terrain_seed_positions(problem, routes, n_nodes, count, rng)
    result: FloatArray = np.concatenate([over, around[: n_paths - count]])
    return result


def _flying(problem: PlanningProblem, polylines: FloatArray) -> NDArray[np.bool_]:
    """(P,) mask: every straight leg of the (P, M, 3) polylines passes the exact check."""
    violation = segments_violation_m(
        problem, polylines[:, :-1].reshape(-1, 3), polylines[:, 1:].reshape(-1, 3)
    )
    result: NDArray[np.bool_] = violation.reshape(polylines.shape[0], -1).max(axis=1) <= 0.0
    return result


def _seed_polylines(problem: PlanningProblem, seeds: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(P, 3n) seeds read as given -> their (P, n, 3) AMSL nodes and (P, n + 2, 3) polylines."""
    nodes = nodes_amsl(problem, seeds)
    ends = [np.broadcast_to(p, (nodes.shape[0], 1, 3)) for p in (problem.start_m, problem.goal_m)]
    return nodes, np.concatenate([ends[0], nodes, ends[1]], axis=1)


def envelope_rejects_flying_seeds(
    problem: PlanningProblem, cost: PathCost, seeds: FloatArray | None
) -> bool:
    """True when `cost` (the optimiser's, with its conservative terrain envelope) rates every
    seed as violating although some seed flies as seeded: then the envelope cannot tell the
    feasible corridor (a canyon narrower than its blocks) from the walls, and the optimiser
    needs the exact clearance check."""
    if seeds is None or len(seeds) == 0 or cost.clearance == "exact":
        return False
    if bool((cost.breakdown(seeds).violation <= 0.0).any()):
        return False
    return bool(_flying(problem, _seed_polylines(problem, seeds)[1]).any())


def _unpenalised(terms: CostBreakdown, weights: tuple[float, float, float, float]) -> FloatArray:
    """(P,) the paper's weighted sum F without the violation penalty."""
    w1, w2, w3, w4 = weights
    result: FloatArray = (
        w1 * terms.length + w2 * terms.threat + w3 * terms.altitude + w4 * terms.smoothness
    )
    return result


def better_flying_seed(
    problem: PlanningProblem,
    cost: PathCost,
    seeds: FloatArray | None,
    polyline: FloatArray,
    feasible: bool,
) -> FloatArray | None:
    """The (n, 3) [x, y, alt_amsl] nodes of the seed to fly instead of the optimised path, or
    None to keep that.

    Candidates are the (P, 3n) seeds read as given whose every leg passes the exact check
    (each is a feasible path as it stands, whatever the optimiser's sampled cost made of it).
    The one with the lowest unpenalised cost F (`cost.path_breakdown`) wins when the optimised
    (n + 2, 3) `polyline` failed its check, or when it costs less than that polyline. Only
    seeds that could win are checked, in one vectorised call."""
    if seeds is None or len(seeds) == 0:
        return None
    nodes, polylines = _seed_polylines(problem, seeds)
    seed_cost = _unpenalised(cost.path_breakdown(polylines), problem.weights)
    limit = np.inf
    if feasible:
        limit = float(_unpenalised(cost.path_breakdown(polyline[None]), problem.weights)[0])
    candidates = np.flatnonzero(seed_cost < limit)
    if candidates.size == 0:
        return None
    flying = candidates[_flying(problem, polylines[candidates])]
    if flying.size == 0:
        return None
    result: FloatArray = nodes[flying[np.argmin(seed_cost[flying])]]
    return result
