"""Coarse-search seeding: particles in the cost's layout, outside the threats, inside the band."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from gcs_planner.planning.cost import PathCost, nodes_amsl, search_bounds
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.geometry import densify
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.planning.seeding import (
    coarse_seed_positions,
    overfly_ceilings_amsl_m,
    problem_bound,
    problem_discs,
    resample_by_arc_length,
)
from gcs_planner.terrain_io import load_terrain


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
