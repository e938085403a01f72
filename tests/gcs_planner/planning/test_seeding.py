"""Coarse-search seeding: particles in the cost's layout, outside the threats, inside the band."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs_planner.planning.cost import PathCost, nodes_amsl, search_bounds
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.geometry import densify
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.route_legs import legs_violation_m
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.planning.seeding import (
    better_flying_seed,
    coarse_seed_positions,
    envelope_rejects_flying_seeds,
    flies_as_seeded,
    overfly_ceilings_amsl_m,
    problem_bound,
    problem_discs,
    resample_by_arc_length,
)
from gcs_planner.planning.visibility_seeds import visibility_seed_positions
from gcs_planner.terrain_io import load_terrain
from tests.gcs_planner.planning.test_terrain_search import (
    CANYON_GOAL,
    CANYON_START,
    _l_canyon,
)
from tests.gcs_planner.planning.test_terrain_search import _problem as _grid_problem


def _problem(
    threats: list[dict[str, Any]], terrain: dict[str, Any] | None = None
) -> PlanningProblem:
    data = {
        "version": 1,
        "name": "seeding-test",
        "origin": {"lat_deg": 0.0, "lon_deg": 0.0},
        "terrain": terrain
        or {
            "synthetic": {
                "rows": 81,
                "cols": 81,
                "cell_size_m": 50.0,
                "peaks": 5,
                "peak_height_m": [50.0, 150.0],
                "peak_sigma_m": [300.0, 600.0],
                "seed": 3,
            }
        },
        "start": {"x_m": 300.0, "y_m": 2000.0, "agl_m": 150.0},
        "goal": {"x_m": 3700.0, "y_m": 2000.0, "agl_m": 150.0},
        "threats": threats,
        "uav": {"diameter_m": 5.0, "danger_margin_m": 50.0, "min_agl_m": 100.0, "max_agl_m": 250.0},
    }
    scenario = parse_scenario(data)
    return PlanningProblem.from_scenario(scenario, load_terrain(scenario.terrain, None))


def _threat(x_m: float, y_m: float, radius_m: float, top_m: float | None = None) -> dict[str, Any]:
    return {"x_m": x_m, "y_m": y_m, "radius_m": radius_m, "top_m": top_m}


BLOCKED = [
    _threat(2000.0, 2000.0, 500.0),
    _threat(1200.0, 1500.0, 250.0),
    _threat(2900.0, 2600.0, 300.0),
]


def _polyline(problem: PlanningProblem, particle: np.ndarray) -> np.ndarray:
    nodes = nodes_amsl(problem, particle[None, :])[0]
    return np.vstack([problem.start_m, nodes, problem.goal_m])


def _min_clearance_m(problem: PlanningProblem, polyline: np.ndarray) -> float:
    dense = densify(polyline, 5.0)
    gaps = np.hypot(dense[:, None, 0] - problem.threat_x_m, dense[:, None, 1] - problem.threat_y_m)
    return float((gaps - problem.collision_radius_m).min())


def test_ceiling_is_the_highest_ground_near_the_disc_plus_max_agl() -> None:
    rows = [[0.0] * 9 for _ in range(9)]
    rows[4][4] = 80.0  # the cell at (2000, 2000), under the threat
    rows[0][8] = 500.0  # the north-east corner, far from it
    terrain = {"grid_m": rows, "cell_size_m": 500.0}
    problem = _problem([_threat(2000.0, 2000.0, 300.0, top_m=200.0)], terrain)
    assert overfly_ceilings_amsl_m(problem) == [80.0 + 250.0]
    assert problem_discs(problem) == []  # 330 m > 200 m + D: can be overflown


def test_shape_layout_and_bounds() -> None:
    problem = _problem(BLOCKED)
    seeds = coarse_seed_positions(problem, 12, 40, np.random.default_rng(0))
    assert seeds.shape == (40, 36)
    lower, upper = search_bounds(problem, 12)
    assert np.all(seeds >= lower) and np.all(seeds <= upper)
    # h (every third number) is AGL inside the band, not an AMSL altitude
    assert np.all((seeds[:, 2::3] >= 100.0) & (seeds[:, 2::3] <= 250.0))


def test_seeds_avoid_collision_zones_and_keep_the_band_along_segments() -> None:
    problem = _problem(BLOCKED)
    seeds = coarse_seed_positions(problem, 20, 30, np.random.default_rng(1))
    checker = PathChecker(problem)
    feasible = 0
    for particle in seeds:
        polyline = _polyline(problem, particle)
        assert _min_clearance_m(problem, polyline) > -1.0
        feasible += checker.check(polyline).feasible
    assert feasible >= 0.9 * len(seeds)


def test_routes_cover_both_sides_of_a_threat_on_the_line() -> None:
    problem = _problem([_threat(2000.0, 2000.0, 500.0)])
    seeds = coarse_seed_positions(problem, 10, 6, np.random.default_rng(0))
    middle_y = seeds[:, 3 * 5 + 1]  # y of node 5, near the threat
    assert middle_y.min() < 2000.0 - 500.0 < 2000.0 + 500.0 < middle_y.max()


def test_same_generator_same_seeds_and_jitter_differs_by_seed() -> None:
    problem = _problem(BLOCKED)
    a = coarse_seed_positions(problem, 8, 20, np.random.default_rng(7))
    b = coarse_seed_positions(problem, 8, 20, np.random.default_rng(7))
    c = coarse_seed_positions(problem, 8, 20, np.random.default_rng(8))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert len({row.tobytes() for row in a}) == 20


def test_bad_counts_are_refused() -> None:
    problem = _problem(BLOCKED)
    with pytest.raises(ValueError, match="n_nodes"):
        coarse_seed_positions(problem, 0, 5, np.random.default_rng(0))
    assert coarse_seed_positions(problem, 4, 0, np.random.default_rng(0)).shape == (0, 12)


def test_resample_by_arc_length_is_even() -> None:
    line = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 100.0]])
    nodes = resample_by_arc_length(line, 3)
    assert np.allclose(nodes, [[100.0, 0.0], [200.0, 0.0], [300.0, 0.0]])
    shifted = resample_by_arc_length(line, 3, shift=0.5)
    assert np.allclose(shifted, [[150.0, 0.0], [250.0, 0.0], [300.0, 50.0]])


def test_bound_is_straight_without_blocking_threats_and_ignores_overflyable_ones() -> None:
    problem = _problem([])
    assert problem_bound(problem).length_m == pytest.approx(3400.0)
    flat = {"grid_m": [[10.0] * 5] * 5, "cell_size_m": 1000.0}
    low = _problem([_threat(2000.0, 2000.0, 400.0, top_m=100.0)], flat)
    tall = _problem([_threat(2000.0, 2000.0, 400.0, top_m=300.0)], flat)
    assert overfly_ceilings_amsl_m(low) == [260.0]  # flat 10 m ground + 250 m max AGL
    assert problem_discs(low) == []
    assert problem_bound(low).length_m == pytest.approx(3400.0)
    assert problem_bound(tall).length_m > 3400.0


def test_seeded_ipso_starts_feasible_where_the_line_is_blocked() -> None:
    problem = _problem(BLOCKED)
    options = PlanOptions(algorithm="ipso", particles=40, iterations=5, nodes=10, seed=2)
    seeded = plan(problem, options)
    cost = PathCost(problem, 10)
    assert seeded.seeded
    assert seeded.history[0] < cost.penalty_offset  # a feasible-level particle from the start
    assert seeded.feasible
    assert seeded.path_length_m <= 1.05 * problem_bound(problem).length_m
    assert math.isfinite(seeded.cost.total if seeded.cost else math.inf)


def test_walled_in_goal_falls_back_to_the_straight_line() -> None:
    ring = [
        _threat(3700.0 + 350.0 * math.cos(a), 2000.0 + 350.0 * math.sin(a), 160.0)
        for a in np.linspace(0.0, 2.0 * math.pi, 10, endpoint=False)
    ]
    problem = _problem(ring)
    assert math.isinf(problem_bound(problem).length_m)
    seeds = coarse_seed_positions(problem, 6, 4, np.random.default_rng(0))
    assert seeds.shape == (4, 18) and np.isfinite(seeds).all()


FLAT = {"grid_m": [[50.0] * 9 for _ in range(9)], "cell_size_m": 500.0}


@settings(max_examples=20, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(800.0, 3200.0), st.floats(800.0, 3200.0), st.floats(50.0, 400.0)),
        min_size=1,
        max_size=5,
    ),
    st.integers(0, 2**32 - 1),
    st.integers(6, 12),  # few long chords can be pinned between two discs
)
def test_seeds_stay_in_bounds_and_out_of_collision_zones(
    threats: list[tuple[float, float, float]], seed: int, n_nodes: int
) -> None:
    clear = [
        (x, y, r)
        for x, y, r in threats
        if math.hypot(x - 300.0, y - 2000.0) > r + 6.0
        and math.hypot(x - 3700.0, y - 2000.0) > r + 6.0
    ]
    if not clear:
        return
    problem = _problem([_threat(x, y, r) for x, y, r in clear], FLAT)
    if math.isinf(problem_bound(problem).length_m):
        return
    seeds = coarse_seed_positions(problem, n_nodes, 12, np.random.default_rng(seed))
    assert seeds.shape == (12, 3 * n_nodes)
    lower, upper = search_bounds(problem, n_nodes)
    assert np.all(seeds >= lower) and np.all(seeds <= upper)
    inside_grid = [
        p
        for p in seeds
        if np.all((p[0::3] > 0) & (p[0::3] < 4000) & (p[1::3] > 0) & (p[1::3] < 4000))
    ]
    for particle in inside_grid:  # nodes clipped to the grid edge may cut a disc there
        # a chord pinched between two close discs may stay a few metres inside (the swarm's
        # penalty handles that); a disc that the routes ignored would be cut by ~its radius
        assert _min_clearance_m(problem, _polyline(problem, particle)) > -10.0


def test_seeds_overfly_a_low_threat_high_enough_or_go_around_it() -> None:
    flat = {"grid_m": [[50.0] * 9 for _ in range(9)], "cell_size_m": 500.0}
    problem = _problem([_threat(2000.0, 2000.0, 400.0, top_m=200.0)], flat)  # band to 300 m
    assert problem_discs(problem) == []  # the bound flies over it
    seeds = coarse_seed_positions(problem, 10, 8, np.random.default_rng(0))
    clearances = []
    for particle in seeds:
        polyline = _polyline(problem, particle)
        dense = densify(polyline, 5.0)
        inside = np.hypot(dense[:, 0] - 2000.0, dense[:, 1] - 2000.0) < 405.0
        # over the disc the path keeps above top + D, so the cost's clear rule applies
        assert np.all(dense[inside, 2] >= 205.0 - 1e-6)
        clearances.append(_min_clearance_m(problem, polyline))
    assert min(clearances) < -300.0  # straight over the threat
    assert max(clearances) > 0.0  # around it


def test_start_inside_an_overflown_threat_is_seeded() -> None:
    flat = {"grid_m": [[50.0] * 9 for _ in range(9)], "cell_size_m": 500.0}
    # the start (150 m AGL = 200 m AMSL) is over a threat whose top is 150 m: above top + D
    problem = _problem([_threat(400.0, 2000.0, 300.0, top_m=150.0)], flat)
    seeds = coarse_seed_positions(problem, 6, 5, np.random.default_rng(0))
    assert seeds.shape == (5, 18) and np.isfinite(seeds).all()


def test_bound_is_infinite_when_a_wall_of_threats_closes_the_map() -> None:
    # a north-south wall of overlapping threats from edge to edge at x = 2000 m
    wall = [_threat(2000.0, y, 160.0) for y in np.arange(-100.0, 4200.0, 250.0)]
    problem = _problem(wall, FLAT)
    assert math.isinf(problem_bound(problem).length_m)
    gap = [t for t in wall if abs(t["y_m"] - 3650.0) > 10.0]  # one threat out: a gap
    assert math.isfinite(problem_bound(_problem(gap, FLAT)).length_m)


def _canyon_problem() -> PlanningProblem:
    return _grid_problem(_l_canyon(), CANYON_START, CANYON_GOAL)


def test_where_the_detour_seeds_fly_the_terrain_search_is_not_run() -> None:
    problem = _problem(BLOCKED)
    seeds = coarse_seed_positions(problem, 10, 12, np.random.default_rng(4))
    around = visibility_seed_positions(problem, 10, 12, np.random.default_rng(4))
    assert flies_as_seeded(problem, around[0])
    assert np.array_equal(seeds, around)


def test_canyon_seeds_fly_where_the_detour_seeds_cannot() -> None:
    problem = _canyon_problem()
    seeds = coarse_seed_positions(problem, 10, 20, np.random.default_rng(0))
    around = visibility_seed_positions(problem, 10, 20, np.random.default_rng(0))
    assert not any(flies_as_seeded(problem, p) for p in around)
    flying = [flies_as_seeded(problem, p) for p in seeds]
    assert all(flying[:12]) and not any(flying[12:])  # 60 % terrain seeds, then the detours
    cost = PathCost(problem, 10)
    assert envelope_rejects_flying_seeds(problem, cost, seeds)
    assert not envelope_rejects_flying_seeds(problem, cost, around)  # none flies
    assert not envelope_rejects_flying_seeds(
        problem, PathCost(problem, 10, clearance="exact"), seeds
    )


def test_planner_flies_the_canyon_at_a_small_budget() -> None:
    problem = _canyon_problem()
    floor_m = (1500.0 - 150.0) + (1800.0 - 500.0)
    for seed in range(3):
        options = PlanOptions(particles=60, iterations=20, nodes=10, seed=seed)
        result = plan(problem, options)
        assert result.feasible, result.reasons
        assert result.path_length_m <= 1.05 * floor_m


def test_a_flying_seed_replaces_a_failed_or_costlier_path_only() -> None:
    problem = _canyon_problem()
    seeds = coarse_seed_positions(problem, 6, 4, np.random.default_rng(0))
    cost = PathCost(problem, 6, node_order="as_given")
    over_plateau = np.linspace(problem.start_m, problem.goal_m, 8)  # straight, into the walls
    chosen = better_flying_seed(problem, cost, seeds, over_plateau, feasible=False)
    assert chosen is not None and chosen.shape == (6, 3)
    assert (
        legs_violation_m(problem, np.vstack([problem.start_m, chosen, problem.goal_m])).max() == 0
    )
    best = np.vstack([problem.start_m, chosen, problem.goal_m])
    assert better_flying_seed(problem, cost, seeds, best, feasible=True) is None  # not cheaper
    assert better_flying_seed(problem, cost, None, over_plateau, feasible=False) is None
    assert better_flying_seed(problem, cost, seeds[4:], over_plateau, feasible=False) is None
