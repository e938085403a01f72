"""A terrain-aware route search: where the ground (not only the threats) is the obstacle.

The search graph is the lattice of `terrain_lattice` lifted to a few AGL levels: a state is a
lattice node and a height above ground h_j (levels spread over the band), and an edge is a
lattice edge flown from level j to level j or a neighbouring one. An edge is usable when both
end levels lie in its AGL window (`route_legs`: the band minus a margin, minus the ground's
bulge above or dip below the edge's ground chord, narrowed by the threats it crosses) and its
altitude change keeps the problem's climb limits; its weight is its 3-D length. The start and
the goal join the lattice nodes near them by legs checked exactly. Dijkstra (scipy) gives the
shortest route; the next routes penalise the lattice edges near the routes found before
(`_REUSE_PENALTY`), which yields distinct corridors (either side of a threat, another valley).

Each route is then pulled taut (any-angle shortcuts in the spirit of Theta*): from each kept
vertex the farthest later vertex whose direct leg has an exact window that joins the window
before it and the one after it becomes the next vertex, so the route keeps few vertices and is
close to the shortest in its corridor. Altitudes come from `route_altitudes`, and every leg of
a returned route passes the exact check (`legs_violation_m`). The lattice never leaves the map,
so neither does a route; lattice edges and legs that leave the scenario's boundary polygon (when
it has one) are not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.route_legs import (
    band_margin_m,
    climb_ok,
    climb_tangents,
    leaves_boundary_m,
    leg_windows,
    legs_violation_m,
    route_altitudes,
    threat_window,
)
from gcs_planner.planning.terrain_lattice import Lattice, lattice_stride, terrain_lattice

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]

DEFAULT_MAX_NODES = 12_000
LEVEL_SHARES = (0.2, 0.5, 0.8)  # AGL levels as shares of the band
_REUSE_PENALTY = 1.6  # weight factor of lattice edges near a route already found
_JOIN_STEPS = 2.5  # start and goal join lattice nodes within this many spacings


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class TerrainRoute:
    """A start-goal route whose every straight leg passes the exact check: `nodes_m` (M, 3)
    [x_m, y_m, alt_amsl_m] from the start to the goal; `length_m` its horizontal length;
    `low_m`, `high_m` (M - 1,) each leg's AGL window (its vertices' AGL lie inside)."""

    nodes_m: FloatArray
    length_m: float
    low_m: FloatArray
    high_m: FloatArray


@dataclass(frozen=True, eq=False)
class _StateGraph:
    matrix: csr_matrix
    lattice_edge: IntArray  # per stored entry of `matrix`: the lattice edge (-1: start/goal)
    base_weight: FloatArray
    levels_m: FloatArray
    start: int
    goal: int


def terrain_routes(
    problem: PlanningProblem,
    max_routes: int = 3,
    max_nodes: int = DEFAULT_MAX_NODES,
    levels: tuple[float, ...] = LEVEL_SHARES,
) -> list[TerrainRoute]:
    """Up to `max_routes` distinct feasible routes, shortest first ([] when the lattice has
    none). Pure: the same problem gives the same routes."""
    lattice = terrain_lattice(problem.terrain, lattice_stride(problem.terrain, max_nodes))
    graph = _state_graph(problem, lattice, levels)
    routes: list[TerrainRoute] = []
    weight = graph.base_weight.copy()
    tree = cKDTree(lattice.xy_m)
    for _ in range(2 * max_routes):
        matrix = csr_matrix((weight, graph.matrix.indices, graph.matrix.indptr), graph.matrix.shape)
        states = _shortest_states(matrix, graph.start, graph.goal)
        if states is None:
            break
        xy = _state_points(problem, lattice, graph, states)
        route = pull_taut(problem, xy) or _route(problem, xy, band_margin_m(problem))
        if route is not None and not any(_same_corridor(route, r) for r in routes):
            routes.append(route)
            if len(routes) >= max_routes:
                break
        lattice_nodes = np.unique(states[1:-1] // graph.levels_m.size)
        if lattice_nodes.size == 0:  # the direct leg: no other corridor can be shorter
            break
        weight = _penalised(lattice, graph, tree, lattice_nodes, weight)
    routes.sort(key=lambda r: r.length_m)
    return routes


def _penalised(
    lattice: Lattice, graph: _StateGraph, tree: cKDTree, used: IntArray, weight: FloatArray
) -> FloatArray:
    """`weight` with the entries of lattice edges within three spacings of the `used` lattice
    nodes multiplied by `_REUSE_PENALTY`."""
    near = tree.query_ball_point(lattice.xy_m[used], r=3.0 * lattice.spacing_m)
    hit = np.zeros(lattice.n_nodes, dtype=bool)
    hit[np.unique(np.concatenate([np.asarray(n, dtype=np.intp) for n in near]))] = True
    on_lattice = graph.lattice_edge >= 0
    edges = graph.lattice_edge[on_lattice]
    touch = np.zeros(weight.size, dtype=bool)
    touch[on_lattice] = hit[lattice.edge_a[edges]] | hit[lattice.edge_b[edges]]
    result: FloatArray = np.where(touch, weight * _REUSE_PENALTY, weight)
    return result


def _state_graph(
    problem: PlanningProblem, lattice: Lattice, shares: tuple[float, ...]
) -> _StateGraph:
    """The directed (node, level) graph with the start and goal states appended."""
    margin = band_margin_m(problem)
    band = problem.max_agl_m - problem.min_agl_m
    levels = problem.min_agl_m + band * np.asarray(shares, dtype=np.float64)
    m = levels.size
    a, b = lattice.edge_a, lattice.edge_b
    low = problem.min_agl_m + margin - lattice.chord_min_m
    high = problem.max_agl_m - margin - lattice.chord_max_m
    ga, gb = lattice.ground_m[a], lattice.ground_m[b]
    high = np.where(leaves_boundary_m(problem, lattice.xy_m[a], lattice.xy_m[b]) > 0, -np.inf, high)
    low, high = threat_window(problem, lattice.xy_m[a], lattice.xy_m[b], ga, gb, low, high, margin)
    up, down = climb_tangents(problem)
    src: list[IntArray] = []
    dst: list[IntArray] = []
    wgt: list[FloatArray] = []
    edge_of: list[IntArray] = []
    for j in range(m):
        for k in range(max(j - 1, 0), min(j + 2, m)):
            ok = (low <= min(levels[j], levels[k])) & (high >= max(levels[j], levels[k]))
            rise = gb + levels[k] - ga - levels[j]
            forward = ok & climb_ok(rise, lattice.length_m, up, down)
            backward = ok & climb_ok(-rise, lattice.length_m, up, down)
            length = np.hypot(lattice.length_m, rise)
            for mask, s_node, s_level, d_node, d_level in (
                (forward, a, j, b, k),
                (backward, b, k, a, j),
            ):
                pick = np.flatnonzero(mask)
                src.append(s_node[pick] * m + s_level)
                dst.append(d_node[pick] * m + d_level)
                wgt.append(length[pick])
                edge_of.append(pick)
    start, goal = lattice.n_nodes * m, lattice.n_nodes * m + 1
    for joined in (
        _end_links(problem, lattice, levels, True),
        _end_links(problem, lattice, levels, False),
    ):
        src.append(joined[0])
        dst.append(joined[1])
        wgt.append(joined[2])
        edge_of.append(np.full(joined[0].size, -1, dtype=np.intp))
    direct = _direct_link(problem)
    if direct is not None:
        src.append(np.array([start]))
        dst.append(np.array([goal]))
        wgt.append(np.array([direct]))
        edge_of.append(np.array([-1], dtype=np.intp))
    size = lattice.n_nodes * m + 2
    row, col = np.concatenate(src), np.concatenate(dst)
    data = np.concatenate(wgt) + 1e-9  # strictly positive: an explicit entry is an edge
    order = np.argsort(row, kind="stable")  # CSR by hand: every (row, col) pair is unique
    indptr = np.concatenate([[0], np.cumsum(np.bincount(row, minlength=size))])
    matrix = csr_matrix((data[order], col[order], indptr), shape=(size, size))
    return _StateGraph(matrix, np.concatenate(edge_of)[order], data[order], levels, start, goal)


def _end_links(
    problem: PlanningProblem, lattice: Lattice, levels: FloatArray, from_start: bool
) -> tuple[IntArray, IntArray, FloatArray]:
    """Exact legs between the start (or goal) and the lattice nodes near it, at every level
    that the leg's window holds together with the end's own AGL: (source, target, weight)."""
    end = problem.start_m if from_start else problem.goal_m
    m = levels.size
    state = lattice.n_nodes * m + (0 if from_start else 1)
    tree_reach = _JOIN_STEPS * max(lattice.spacing_m, 1e-9)
    gaps = np.hypot(lattice.xy_m[:, 0] - end[0], lattice.xy_m[:, 1] - end[1])
    near = np.flatnonzero(gaps <= tree_reach)
    if near.size < 4:
        near = np.argsort(gaps)[: min(9, lattice.n_nodes)]
    margin = band_margin_m(problem)
    ends = np.broadcast_to(end[:2], (near.size, 2))
    low, high = leg_windows(problem, ends, lattice.xy_m[near], margin)
    end_agl = end[2] - float(problem.terrain.height_at(np.array(end[0]), np.array(end[1])))
    end_ok = (low - margin <= end_agl + 1e-6) & (end_agl - 1e-6 <= high + margin)
    up, down = climb_tangents(problem)
    sources: list[IntArray] = []
    targets: list[IntArray] = []
    weights: list[FloatArray] = []
    for j, level in enumerate(levels):
        rise = lattice.ground_m[near] + level - end[2]  # end -> node
        if not from_start:
            rise = -rise  # node -> goal
        ok = end_ok & (low <= level) & (level <= high)
        ok &= climb_ok(rise, gaps[near], up, down)
        pick = near[ok]
        nodes = pick * m + j
        weights.append(np.hypot(gaps[pick], rise[ok]))
        if from_start:
            sources.append(np.full(pick.size, state, dtype=np.intp))
            targets.append(nodes.astype(np.intp))
        else:
            sources.append(nodes.astype(np.intp))
            targets.append(np.full(pick.size, state, dtype=np.intp))
    return np.concatenate(sources), np.concatenate(targets), np.concatenate(weights)


def _direct_link(problem: PlanningProblem) -> float | None:
    """The straight start-goal leg's 3-D length when it passes the exact check, else None."""
    polyline = np.vstack([problem.start_m, problem.goal_m])
    if legs_violation_m(problem, polyline)[0] > 0.0:
        return None
    return float(np.linalg.norm(problem.goal_m - problem.start_m))


def _shortest_states(matrix: csr_matrix, start: int, goal: int) -> IntArray | None:
    dist, pred = dijkstra(matrix, directed=True, indices=start, return_predecessors=True)
    if not np.isfinite(dist[goal]):
        return None
    states = [goal]
    while states[-1] != start:
        states.append(int(pred[states[-1]]))
    return np.array(states[::-1], dtype=np.intp)


def _state_points(
    problem: PlanningProblem, lattice: Lattice, graph: _StateGraph, states: IntArray
) -> FloatArray:
    """(M, 2) horizontal vertices of a state path, start and goal included."""
    nodes = states[1:-1] // graph.levels_m.size
    return np.vstack([problem.start_m[:2], lattice.xy_m[nodes], problem.goal_m[:2]])


def pull_taut(problem: PlanningProblem, xy: FloatArray) -> TerrainRoute | None:
    """The (M, 2) route (start .. goal) with shortcuts: from each kept vertex, the farthest
    vertex ahead whose direct leg's exact window meets the windows before and after it (tried
    at every offset up to 8, then at offsets growing by 40 % and the goal, then bisected
    between the farthest that joins and the next). None when the kept legs admit no altitudes
    or fail the exact check."""
    margin = band_margin_m(problem)
    step_low, step_high = leg_windows(problem, xy[:-1], xy[1:], margin)
    ground = problem.terrain.height_at(xy[[0, -1], 0], xy[[0, -1], 1])
    goal_agl = problem.goal_m[2] - float(ground[1])
    last = xy.shape[0] - 1
    after_low = np.append(step_low[1:], goal_agl - margin)  # the window after vertex i + 1
    after_high = np.append(step_high[1:], goal_agl + margin)
    start_agl = problem.start_m[2] - float(ground[0])
    incoming = (start_agl - margin, start_agl + margin)

    def joins(i: int, ahead: IntArray) -> tuple[BoolArray, FloatArray, FloatArray]:
        low, high = leg_windows(problem, np.broadcast_to(xy[i], (ahead.size, 2)), xy[ahead], margin)
        ok = (low <= high) & (low <= incoming[1]) & (high >= incoming[0])
        ok &= (low <= after_high[ahead - 1]) & (high >= after_low[ahead - 1])
        return ok, low, high

    keep, i = [0], 0
    while i < last:
        offsets = np.unique(np.r_[np.arange(1, 9), np.rint(8 * 1.4 ** np.arange(1, 60))])
        offsets = np.append(offsets[offsets < last - i], last - i).astype(np.intp)
        ok, low, high = joins(i, i + offsets)
        best = int(np.flatnonzero(ok).max()) if ok.any() else 0
        step, window = int(offsets[best]), (float(low[best]), float(high[best]))
        beyond = int(offsets[best + 1]) if best + 1 < offsets.size else step + 1
        while beyond - step > 1:
            middle = (step + beyond) // 2
            ok, low, high = joins(i, np.array([i + middle]))
            if ok[0]:
                step, window = middle, (float(low[0]), float(high[0]))
            else:
                beyond = middle
        i += step
        keep.append(i)
        incoming = window
    return _route(problem, xy[np.array(keep)], margin)


def _route(problem: PlanningProblem, xy: FloatArray, margin: float) -> TerrainRoute | None:
    low, high = leg_windows(problem, xy[:-1], xy[1:], margin)
    z = route_altitudes(problem, xy, low, high, end_slack_m=margin)
    if z is None:
        return None
    nodes = np.column_stack([xy, z])
    if legs_violation_m(problem, nodes).max() > 0.0:
        return None
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    return TerrainRoute(nodes, length, low, high)


def _same_corridor(a: TerrainRoute, b: TerrainRoute) -> bool:
    """Routes whose vertices all lie within 2 % of the longer one's length of the other."""
    scale = 0.02 * max(a.length_m, b.length_m)
    tree = cKDTree(_dense(b.nodes_m[:, :2], scale))
    gap, _ = tree.query(_dense(a.nodes_m[:, :2], scale))
    return bool(np.max(gap) <= scale)


def _dense(xy: FloatArray, step_m: float) -> FloatArray:
    steps = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    at = np.linspace(0.0, arc[-1], max(2, int(arc[-1] / max(step_m, 1e-9)) + 1))
    return np.column_stack([np.interp(at, arc, xy[:, 0]), np.interp(at, arc, xy[:, 1])])
