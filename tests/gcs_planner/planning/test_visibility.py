"""The visibility bound: exact on hand cases, a lower bound on feasible paths, never in a disc."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcs_planner.planning.detours import detour_alternatives, same_route
from gcs_planner.planning.seeding import collision_discs
from gcs_planner.planning.visibility import Disc, polyline_length_m, shortest_path

START = (0.0, 0.0)
GOAL = (1000.0, 0.0)


def _min_gap(polyline: np.ndarray, disc: Disc) -> float:
    """Smallest distance from the disc centre to the polyline, minus the radius."""
    c = np.array([disc.x_m, disc.y_m])
    p, q = polyline[:-1], polyline[1:]
    d = q - p
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    t = np.clip(np.einsum("ij,ij->i", c - p, d) / dd, 0.0, 1.0)
    return float(np.min(np.linalg.norm(p + t[:, None] * d - c, axis=1))) - disc.radius_m


def _polyline_feasible(polyline: np.ndarray, discs: list[Disc], tol_m: float = 1e-6) -> bool:
    return all(_min_gap(polyline, disc) >= -tol_m for disc in discs)


def _circumscribed_graph_length(
    start: tuple[float, float], goal: tuple[float, float], discs: list[Disc], sides: int = 180
) -> float:
    """An independent upper bound: shortest path through circumscribed-polygon vertices.

    Every edge is checked against every disc, so the result is a feasible polyline's length.
    """
    pts = [np.array(start), np.array(goal)]
    for disc in discs:
        radius = disc.radius_m / math.cos(math.pi / sides) * (1 + 1e-9)
        for k in range(sides):
            a = 2 * math.pi * k / sides
            p = np.array([disc.x_m + radius * math.cos(a), disc.y_m + radius * math.sin(a)])
            if all(math.hypot(p[0] - o.x_m, p[1] - o.y_m) >= o.radius_m for o in discs):
                pts.append(p)
    n = len(pts)
    arr = np.array(pts)
    p, q = arr[:, None, :], arr[None, :, :]
    d = q - p
    dd = np.maximum(np.sum(d * d, axis=-1), 1e-300)
    ok = np.ones((n, n), dtype=bool)
    for disc in discs:
        c = np.array([disc.x_m, disc.y_m])
        t = np.clip(np.sum((c - p) * d, axis=-1) / dd, 0.0, 1.0)
        ok &= np.linalg.norm(p + t[..., None] * d - c, axis=-1) >= disc.radius_m
    weight = np.where(ok, np.linalg.norm(d, axis=-1), math.inf)
    dist = np.full(n, math.inf)
    dist[0] = 0.0
    done = np.zeros(n, dtype=bool)
    for _ in range(n):
        u = int(np.argmin(np.where(done, math.inf, dist)))
        if math.isinf(dist[u]):
            break
        done[u] = True
        dist = np.minimum(dist, dist[u] + weight[u])
    return float(dist[1])


def test_straight_line_when_nothing_blocks() -> None:
    path = shortest_path(START, GOAL, [Disc(500.0, 300.0, 100.0)])
    assert path.length_m == pytest.approx(1000.0)
    assert path.polyline_m.shape == (2, 2)


def test_single_disc_matches_tangent_arc_tangent() -> None:
    disc = Disc(500.0, 0.0, 100.0)
    path = shortest_path(START, GOAL, [disc])
    tangent = math.sqrt(500.0**2 - 100.0**2)
    arc = 100.0 * (math.pi - 2 * math.acos(100.0 / 500.0))
    assert path.length_m == pytest.approx(2 * tangent + arc, rel=1e-12)
    assert _polyline_feasible(path.polyline_m, [disc])
    assert polyline_length_m(path.polyline_m) == pytest.approx(path.length_m, rel=1e-3)


def test_overlapping_discs_use_outer_bitangent() -> None:
    discs = [Disc(400.0, 0.0, 100.0), Disc(550.0, 0.0, 100.0)]
    path = shortest_path(START, GOAL, discs)
    # the two-disc peanut is wrapped like one capsule: tangent, arc, bitangent, arc, tangent
    expected = 150.0
    for dist in (400.0, 450.0):  # from start to the first centre, from the second to the goal
        expected += math.sqrt(dist**2 - 100.0**2) + 100.0 * (math.pi / 2 - math.acos(100.0 / dist))
    assert path.length_m == pytest.approx(expected, rel=1e-12)
    assert _polyline_feasible(path.polyline_m, discs)


def test_walled_in_goal_has_no_path() -> None:
    ring = [
        Disc(1000.0 + 300 * math.cos(a), 300 * math.sin(a), 120.0)
        for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)
    ]
    assert math.isinf(shortest_path(START, GOAL, ring).length_m)
    assert detour_alternatives(START, GOAL, ring) == []


def test_endpoint_inside_a_disc_is_refused() -> None:
    with pytest.raises(ValueError, match="start"):
        shortest_path(START, GOAL, [Disc(0.0, 0.0, 10.0)])


def test_threat_that_can_be_overflown_is_dropped() -> None:
    threats = [(500.0, 0.0, 100.0, 250.0), (800.0, 0.0, 50.0, None), (200.0, 0.0, 50.0, 400.0)]
    discs = collision_discs(threats, diameter_m=5.0, ceilings_amsl_m=[300.0, 300.0, 300.0])
    assert discs == [Disc(800.0, 0.0, 55.0), Disc(200.0, 0.0, 55.0)]
    assert len(collision_discs(threats, diameter_m=5.0)) == 3


def test_alternatives_pass_each_side_and_start_with_the_bound() -> None:
    disc = Disc(500.0, 0.0, 100.0)
    alternatives = detour_alternatives(START, GOAL, [disc])
    assert len(alternatives) == 2  # symmetric: left and right, same length, both kept
    assert alternatives[0].length_m == pytest.approx(alternatives[1].length_m)
    assert not same_route(alternatives[0], alternatives[1])
    assert same_route(alternatives[0], alternatives[0])
    offset = Disc(500.0, 20.0, 100.0)
    alternatives = detour_alternatives(START, GOAL, [offset])
    assert len(alternatives) == 2
    assert alternatives[0].length_m == pytest.approx(shortest_path(START, GOAL, [offset]).length_m)
    # the shorter detour passes below (south of) the disc, the other above it
    assert np.min(alternatives[0].polyline_m[:, 1]) < 0 < np.max(alternatives[1].polyline_m[:, 1])


discs_strategy = st.lists(
    st.builds(
        Disc,
        st.floats(100.0, 900.0),
        st.floats(-300.0, 300.0),
        st.floats(20.0, 200.0),
    ),
    min_size=0,
    max_size=5,
)


def _usable(discs: list[Disc]) -> bool:
    return all(
        math.hypot(p[0] - d.x_m, p[1] - d.y_m) > d.radius_m * 1.01
        for d in discs
        for p in (START, GOAL)
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(discs_strategy)
def test_bound_is_below_every_feasible_polyline_and_path_stays_out(discs: list[Disc]) -> None:
    if not _usable(discs):
        return
    path = shortest_path(START, GOAL, discs)
    upper = _circumscribed_graph_length(START, GOAL, discs, sides=90)
    if math.isinf(path.length_m):
        assert math.isinf(upper)
        return
    assert path.length_m >= math.dist(START, GOAL) - 1e-9
    assert path.length_m <= upper + 1e-6
    # exact, not just low: a fine feasible polyline is within 0.2 % of it
    assert upper <= path.length_m * 1.002
    assert _polyline_feasible(path.polyline_m, discs, tol_m=1e-3)
    assert polyline_length_m(path.polyline_m) >= path.length_m - 1e-6


@settings(max_examples=25, deadline=None)
@given(
    discs_strategy,
    st.lists(st.tuples(st.floats(-200, 1200), st.floats(-800, 800)), min_size=1, max_size=4),
)
def test_bound_below_random_feasible_polylines(
    discs: list[Disc], via: list[tuple[float, float]]
) -> None:
    if not _usable(discs):
        return
    line = np.array([START, *via, GOAL])
    path = shortest_path(START, GOAL, discs)
    if _polyline_feasible(line, discs, tol_m=0.0):
        assert path.length_m <= polyline_length_m(line) + 1e-9
    for alternative in detour_alternatives(START, GOAL, discs, max_paths=4, max_forced=3):
        assert alternative.length_m >= path.length_m - 1e-9
        assert _polyline_feasible(alternative.polyline_m, discs, tol_m=1e-3)
        assert np.allclose(alternative.polyline_m[0], START)
        assert np.allclose(alternative.polyline_m[-1], GOAL)


def test_near_identical_discs_are_one_obstacle() -> None:
    twins = [Disc(114.0, 0.0, 20.0), Disc(114.0, 3e-299, 20.0), Disc(114.0, 0.0, 20.0)]
    path = shortest_path(START, GOAL, twins)
    assert math.isfinite(path.length_m) and path.length_m > 1000.0
    assert _polyline_feasible(path.polyline_m, twins, tol_m=1e-3)
    assert path.length_m == pytest.approx(shortest_path(START, GOAL, twins[:1]).length_m)


def test_many_overlapping_discs_stay_exact_and_out() -> None:
    rng = np.random.default_rng(7)
    discs = [
        Disc(float(x), float(y), float(r))
        for x, y, r in zip(
            rng.uniform(150.0, 850.0, 40),
            rng.uniform(-400.0, 400.0, 40),
            rng.uniform(20.0, 90.0, 40),
            strict=True,
        )
    ]
    discs = [d for d in discs if _usable([d])]
    path = shortest_path(START, GOAL, discs)
    assert math.isfinite(path.length_m)
    assert _polyline_feasible(path.polyline_m, discs, tol_m=1e-3)
    assert path.length_m <= _circumscribed_graph_length(START, GOAL, discs, sides=24) + 1e-6
    alternatives = detour_alternatives(START, GOAL, discs, max_paths=6)
    lengths = [a.length_m for a in alternatives]
    assert lengths == sorted(lengths) and lengths[0] == pytest.approx(path.length_m)
    for alternative in alternatives:
        assert _polyline_feasible(alternative.polyline_m, discs, tol_m=1e-3)


MAP = (0.0, 0.0, 1000.0, 600.0)  # x_min, y_min, x_max, y_max


def _wall(gap_m: float | None) -> list[Disc]:
    """Discs of radius 60 along x = 500 from below the map to above it, overlapping, with one
    gap of `gap_m` between two of them 100 m from the northern edge (None: closed)."""
    gap_y = 500.0
    spacing = 100.0 if gap_m is None else 120.0 + gap_m
    below = [gap_y - 0.5 * spacing - 100.0 * i for i in range(8)]
    above = [gap_y + 0.5 * spacing + 100.0 * i for i in range(3)]
    return [Disc(500.0, y, 60.0) for y in below + above]


def test_a_wall_across_the_map_is_passed_through_its_gap_not_round_its_end() -> None:
    start, goal = (100.0, 300.0), (900.0, 300.0)
    open_wall = shortest_path(start, goal, _wall(6.0), MAP)
    through_gap = math.dist(start, (500.0, 500.0)) + math.dist((500.0, 500.0), goal)
    assert open_wall.length_m == pytest.approx(through_gap, rel=1e-3)
    assert np.all(open_wall.polyline_m[:, 1] <= 600.0)
    closed = shortest_path(start, goal, _wall(None), MAP)
    assert math.isinf(closed.length_m)
    # without the map the closed wall is passed round its end, outside the map
    unbounded = shortest_path(start, goal, _wall(None))
    assert math.isfinite(unbounded.length_m) and unbounded.polyline_m[:, 1].max() > 600.0
    assert detour_alternatives(start, goal, _wall(None), bounds=MAP) == []


def test_an_arc_that_would_leave_the_map_is_not_used() -> None:
    disc = Disc(500.0, 80.0, 150.0)  # pokes out of the southern edge
    start, goal = (100.0, 60.0), (900.0, 60.0)
    unbounded = shortest_path(start, goal, [disc])
    bounded = shortest_path(start, goal, [disc], MAP)
    assert unbounded.polyline_m[:, 1].min() < 0.0  # the short way is south of the disc
    assert bounded.length_m > unbounded.length_m
    assert bounded.polyline_m[:, 1].min() >= 0.0 and bounded.polyline_m[:, 1].max() > 230.0
    assert _polyline_feasible(bounded.polyline_m, [disc], tol_m=0.1)


def test_an_end_point_outside_the_map_is_refused() -> None:
    with pytest.raises(ValueError, match="goal: outside the map"):
        shortest_path((100.0, 100.0), (1100.0, 100.0), [], MAP)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(
        st.tuples(st.floats(0.0, 1000.0), st.floats(0.0, 600.0), st.floats(10.0, 200.0)),
        min_size=1,
        max_size=6,
    )
)
def test_paths_in_the_map_stay_in_it_and_are_never_shorter(
    raw: list[tuple[float, float, float]],
) -> None:
    start, goal = (20.0, 300.0), (980.0, 300.0)
    discs = [
        Disc(x, y, r)
        for x, y, r in raw
        if math.hypot(x - start[0], y - start[1]) > r + 1.0
        and math.hypot(x - goal[0], y - goal[1]) > r + 1.0
    ]
    bounded = shortest_path(start, goal, discs, MAP)
    unbounded = shortest_path(start, goal, discs)
    assert bounded.length_m >= unbounded.length_m * (1.0 - 1e-9)
    if math.isfinite(bounded.length_m):
        line = bounded.polyline_m
        assert np.all((line[:, 0] >= 0.0) & (line[:, 0] <= 1000.0))
        assert np.all((line[:, 1] >= 0.0) & (line[:, 1] <= 600.0))
        assert _polyline_feasible(
            line, discs, tol_m=0.05 + 3e-4 * max((d.radius_m for d in discs), default=0.0)
        )
        assert polyline_length_m(line) >= bounded.length_m * (1.0 - 1e-6)
