"""The terrain-aware search: routes that fly as they stand, inside the map, near the shortest."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcs_planner.planning.exact import agl_extremes
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.polygon import polyline_outside_polygon
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.route_legs import legs_violation_m, route_altitudes
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.planning.terrain_lattice import lattice_stride, terrain_lattice
from gcs_planner.planning.terrain_search import pull_taut, terrain_routes
from gcs_planner.planning.terrain_seeds import route_nodes, terrain_seed_positions
from gcs_planner.terrain_io import load_terrain

CELL_M = 50.0


def _problem(
    grid: np.ndarray,
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    band: tuple[float, float] = (30.0, 150.0),
    threats: list[dict[str, Any]] | None = None,
    boundary: list[list[float]] | None = None,
    **uav: float,
) -> PlanningProblem:
    data = {
        "version": 1,
        "name": "terrain-search-test",
        "origin": {"lat_deg": 0.0, "lon_deg": 0.0},
        "terrain": {"grid_m": grid.tolist(), "cell_size_m": CELL_M},
        "start": {"x_m": start[0], "y_m": start[1], "agl_m": start[2]},
        "goal": {"x_m": goal[0], "y_m": goal[1], "agl_m": goal[2]},
        "threats": threats or [],
        "uav": {
            "diameter_m": 5.0,
            "danger_margin_m": 20.0,
            "min_agl_m": band[0],
            "max_agl_m": band[1],
            **uav,
        },
    }
    if boundary is not None:
        data["boundary"] = boundary
    scenario = parse_scenario(data)
    return PlanningProblem.from_scenario(scenario, load_terrain(scenario.terrain, None))


def _l_canyon() -> np.ndarray:
    """A 500 m plateau (41 x 41 cells of 50 m, row 0 north) cut by an L-shaped canyon three cells
    wide: west-east along y = 500 m, then south-north along x = 1500 m."""
    grid = np.full((41, 41), 500.0)
    south = grid[::-1]  # row 0 south: a view
    south[9:12, 2:32] = 0.0  # y = 450..550 m, x = 100..1550 m
    south[9:38, 29:32] = 0.0  # x = 1450..1550 m, y = 450..1850 m
    return grid


CANYON_START = (150.0, 500.0, 90.0)
CANYON_GOAL = (1500.0, 1800.0, 90.0)


def _horizontal_m(nodes: np.ndarray) -> float:
    return float(np.hypot(*np.diff(nodes[:, :2], axis=0).T).sum())


def test_canyon_route_flies_as_it_stands_and_follows_the_floor() -> None:
    problem = _problem(_l_canyon(), CANYON_START, CANYON_GOAL)
    routes = terrain_routes(problem)
    assert routes
    for route in routes:
        assert np.allclose(route.nodes_m[0], problem.start_m)
        assert np.allclose(route.nodes_m[-1], problem.goal_m)
        assert legs_violation_m(problem, route.nodes_m).max() == 0.0
        assert PathChecker(problem).check(route.nodes_m).feasible
    # the floor's corner is at (1500, 500): round it, never over the plateau
    along_floor = (1500.0 - 150.0) + (1800.0 - 500.0)
    assert routes[0].length_m <= 1.01 * along_floor
    assert routes[0].length_m >= math.dist(CANYON_START[:2], CANYON_GOAL[:2])
    assert routes[0].nodes_m.shape[0] <= 6  # pulled taut: a few vertices, not a lattice walk


def test_straight_leg_when_it_flies() -> None:
    flat = np.full((11, 11), 20.0)
    problem = _problem(flat, (50.0, 50.0, 90.0), (450.0, 400.0, 90.0))
    routes = terrain_routes(problem)
    assert len(routes) == 1 and routes[0].nodes_m.shape[0] == 2


def test_cliffs_are_climbed_only_without_a_climb_limit() -> None:
    grid = np.zeros((21, 21))
    south = grid[::-1]
    south[12:19, 12:19] = 600.0
    south[14:17, 14:17] = 0.0  # a pit inside the walls, 150 m across
    start, goal = (100.0, 100.0, 90.0), (750.0, 750.0, 90.0)
    steep = terrain_routes(_problem(grid, start, goal))
    assert steep  # up and down the 600 m walls on legs that follow them exactly
    assert legs_violation_m(_problem(grid, start, goal), steep[0].nodes_m).max() == 0.0
    limited = _problem(grid, start, goal, max_climb_deg=45.0, max_descent_deg=45.0)
    assert terrain_routes(limited) == []


def test_climb_limit_is_honoured() -> None:
    ramp = np.tile(np.clip((np.arange(21) - 8) * 60.0, 0.0, 300.0), (21, 1))  # rises to the east
    start, goal = (100.0, 500.0, 90.0), (900.0, 500.0, 90.0)
    free = _problem(ramp, start, goal, band=(30.0, 100.0))
    limited = _problem(ramp, start, goal, band=(30.0, 100.0), max_climb_deg=30.0)
    assert terrain_routes(free)[0].length_m == pytest.approx(800.0)  # straight up the ramp
    routes = terrain_routes(limited)
    assert routes  # a zigzag, up a 50 deg slope at most 30 deg
    for route in routes:
        rise = np.diff(route.nodes_m[:, 2])
        run = np.hypot(*np.diff(route.nodes_m[:, :2], axis=0).T)
        assert np.all(rise <= math.tan(math.radians(30.0)) * run + 1e-6)
        assert route.length_m > 800.0


def test_threats_of_unbounded_height_are_passed_round() -> None:
    flat = np.zeros((21, 21))
    threat = {"x_m": 500.0, "y_m": 500.0, "radius_m": 150.0, "top_m": None}
    problem = _problem(flat, (100.0, 500.0, 90.0), (900.0, 500.0, 90.0), threats=[threat])
    routes = terrain_routes(problem)
    assert routes
    for route in routes:
        assert legs_violation_m(problem, route.nodes_m).max() == 0.0
    sides = {np.sign(r.nodes_m[1:-1, 1].mean() - 500.0) for r in routes}
    assert sides == {-1.0, 1.0}  # the penalised reuse finds both sides


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(0, 2**32 - 1),
    st.floats(50.0, 400.0),
    st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0)),
)
def test_every_route_flies_and_stays_in_the_map(
    seed: int, relief_m: float, ends: tuple[float, float, float, float]
) -> None:
    rng = np.random.default_rng(seed)
    grid = rng.uniform(0.0, relief_m, (12, 14))
    width, height = 13 * CELL_M, 11 * CELL_M
    start = (ends[0] * width, ends[1] * height, 90.0)
    goal = (ends[2] * width, ends[3] * height, 90.0)
    if math.dist(start[:2], goal[:2]) < 1.0:
        return
    problem = _problem(grid, start, goal)
    for route in terrain_routes(problem):
        assert legs_violation_m(problem, route.nodes_m).max() == 0.0
        assert np.all(route.nodes_m[:, 0] >= 0.0) and np.all(route.nodes_m[:, 0] <= width)
        assert np.all(route.nodes_m[:, 1] >= 0.0) and np.all(route.nodes_m[:, 1] <= height)
        agl = route.nodes_m[:, 2] - problem.terrain.height_at(
            route.nodes_m[:, 0], route.nodes_m[:, 1]
        )
        assert np.all(agl >= 30.0 - 1e-6) and np.all(agl <= 150.0 + 1e-6)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 4))
def test_sampled_lattice_chords_never_exceed_the_exact_extremes(seed: int, stride: int) -> None:
    grid = np.random.default_rng(seed).uniform(0.0, 300.0, (13, 11))
    terrain = Terrain(grid, 40.0, 55.0)
    lattice = terrain_lattice(terrain, stride)
    a = np.column_stack([lattice.xy_m[lattice.edge_a], lattice.ground_m[lattice.edge_a]])
    b = np.column_stack([lattice.xy_m[lattice.edge_b], lattice.ground_m[lattice.edge_b]])
    exact = agl_extremes(terrain, a, b)
    assert np.all(lattice.chord_min_m >= exact.min_agl_m - 1e-6)
    assert np.all(lattice.chord_max_m <= exact.max_agl_m + 1e-6)
    assert np.all(lattice.chord_min_m <= 0.0) and np.all(lattice.chord_max_m >= 0.0)


def test_lattice_stride_keeps_the_node_budget_and_is_cached() -> None:
    terrain = Terrain(np.zeros((301, 201)), 5.0, 5.0)
    stride = lattice_stride(terrain, 1000)
    lattice = terrain_lattice(terrain, stride)
    assert lattice.n_nodes <= 1000
    assert lattice_stride(terrain, 10**6) == 1
    assert terrain_lattice(terrain, stride) is lattice
    assert lattice.xy_m[:, 0].max() == terrain.width_m  # the lattice spans the whole map
    assert lattice.xy_m[:, 1].max() == terrain.height_m


def test_route_altitudes_keep_windows_and_climbs_or_give_none() -> None:
    flat = np.zeros((11, 11))
    problem = _problem(flat, (0.0, 0.0, 90.0), (500.0, 0.0, 90.0), max_climb_deg=10.0)
    xy = np.array([[0.0, 0.0], [100.0, 0.0], [200.0, 0.0], [500.0, 0.0]])
    low, high = np.full(3, 40.0), np.full(3, 140.0)
    z = route_altitudes(problem, xy, low, high, prefer=1.0)
    assert z is not None and z[0] == 90.0 and z[-1] == 90.0
    assert np.all(np.diff(z) <= math.tan(math.radians(10.0)) * np.diff(xy[:, 0]) + 1e-9)
    assert z[1] == pytest.approx(90.0 + 100.0 * math.tan(math.radians(10.0)))  # climb-limited
    narrow = np.array([40.0, 135.0, 40.0]), np.array([60.0, 140.0, 140.0])
    assert route_altitudes(problem, xy, *narrow) is None  # 75 m up in 100 m at most 10 deg


def test_pull_taut_removes_needless_vertices() -> None:
    flat = np.full((11, 11), 5.0)
    problem = _problem(flat, (0.0, 0.0, 90.0), (500.0, 500.0, 90.0))
    staircase = np.array([[i * 50.0, j * 50.0] for i in range(11) for j in (i, i + 1) if j <= 10])
    staircase = np.vstack([staircase, [500.0, 500.0]])
    route = pull_taut(problem, staircase)
    assert route is not None and route.nodes_m.shape[0] == 2


def test_seeds_from_routes_keep_every_vertex_and_fly() -> None:
    problem = _problem(_l_canyon(), CANYON_START, CANYON_GOAL)
    routes = terrain_routes(problem)
    seeds = terrain_seed_positions(problem, routes, 12, 9, np.random.default_rng(3))
    assert seeds.shape == (9, 36)
    checker = PathChecker(problem)
    for particle in seeds:
        nodes = particle.reshape(-1, 3).copy()
        nodes[:, 2] += problem.terrain.height_at(nodes[:, 0], nodes[:, 1])
        polyline = np.vstack([problem.start_m, nodes, problem.goal_m])
        assert legs_violation_m(problem, polyline).max() == 0.0
        assert checker.check(polyline).feasible
    assert len({row.tobytes() for row in seeds}) == 9
    corner = routes[0].nodes_m[1:-1, :2]
    first = seeds[0].reshape(-1, 3)[:, :2]
    assert all(np.min(np.hypot(*(first - v).T)) < 1e-9 for v in corner)


def test_a_route_with_more_vertices_than_nodes_is_thinned() -> None:
    problem = _problem(_l_canyon(), CANYON_START, CANYON_GOAL)
    route = terrain_routes(problem)[0]
    nodes = route_nodes(problem, route, 1)
    assert nodes.shape == (1, 3)


def test_routes_keep_inside_the_boundary_polygon() -> None:
    flat = np.zeros((21, 21))
    u_shape = [[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0], [700.0, 1000.0], [700.0, 300.0],
               [300.0, 300.0], [300.0, 1000.0], [0.0, 1000.0]]  # fmt: skip
    start, goal = (150.0, 800.0, 90.0), (850.0, 800.0, 90.0)
    problem = _problem(flat, start, goal, boundary=u_shape)
    straight = np.vstack([problem.start_m, problem.goal_m])
    assert legs_violation_m(problem, straight)[0] > 0.0  # the line leaves the U
    routes = terrain_routes(problem)
    assert routes
    for route in routes:
        assert polyline_outside_polygon(route.nodes_m, problem.boundary_m) is None
        assert PathChecker(problem).check(route.nodes_m).feasible
    taut = 2 * math.hypot(150.0, 500.0) + 400.0  # round the U's two inner corners
    assert taut - 1e-6 <= routes[0].length_m <= 1.01 * taut
