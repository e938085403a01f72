"""The path cost F = w1 F1 + w2 F2 + w3 F3 + w4 F4 (eq. 1-7, read with the notes) plus a
penalised terrain/threat violation, vectorised over a whole swarm.

Particle layout (what every optimiser and seed source uses): a particle is the `n` free nodes of
the path between start and goal, `3n` numbers, node by node: `[x_0, y_0, h_0, x_1, y_1, h_1, ...]`
with x, y in the local frame (metres) and h the node's height above ground (AGL, metres). The node's
altitude is `terrain(x, y) + h` (AMSL). Search bounds (`search_bounds`): x in [0, width_m],
y in [0, height_m], h in [min_agl_m, max_agl_m]. `nodes_amsl` turns particles into AMSL nodes.

Terms, per path (start, nodes, goal) with segments j and threats k:
- F1: sum of 3-D segment lengths (m).
- F2: sum over segments and threats of the danger cost `clip((R_k+D+S) - d, 0, S)` (m), d the
  horizontal distance from the threat's axis to the segment; a segment with both ends at or above
  `top_k + D` is clear of threat k.
- F3: standard deviation of the free nodes' altitudes AMSL (m).
- F4: `a1 * sum(turn) + a2 * sum(|climb_j - climb_{j-1}|)` (rad), turn = atan2(|a x b|, a . b)
  between consecutive horizontal projections, climb = atan2(dz, horizontal length).
- violation (m): depth inside collision zones `max(R_k + D - d, 0)`, the metres by which a
  segment climbs (descends) beyond `tan(max_climb_deg)` (`max_descent_deg`) times its
  horizontal length when the scenario sets those limits, plus AGL-band violation at
  the free ends and `samples_per_segment` interior samples of every segment, checked against
  a conservative multi-level block envelope of the terrain (`clearance="envelope"`, base
  blocks of `envelope_block` sample spacings) or bilinear heights (`clearance="exact"`).
  The threat terms are computed in `threat_cost`. The optimiser sees
  `penalty_offset + penalty_per_m * violation` on top of F when violation > 0: large, finite and
  growing with depth, so the swarm is pulled toward feasibility.

Speed: everything is computed for the whole swarm at once in `precision` (float32 by default,
float64 for exact checks); per-problem arrays are prepared once in the constructor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.envelope import TerrainEnvelope
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.terrain import bilinear
from gcs_planner.planning.threat_cost import Segments, ThreatArrays, threat_terms

FloatArray = NDArray[np.float64]
WorkArray = NDArray[Any]  # float32 or float64, the working precision


@dataclass(frozen=True, eq=False)  # holds arrays: identity, not value, equality
class CostBreakdown:
    """Per-path terms, each of shape (P,) float64."""

    total: FloatArray
    length: FloatArray
    threat: FloatArray
    altitude: FloatArray
    smoothness: FloatArray
    violation: FloatArray


def search_bounds(problem: PlanningProblem, n_nodes: int) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds, each (3 * n_nodes,), in the particle layout."""
    terrain = problem.terrain
    lower = np.tile([0.0, 0.0, problem.min_agl_m], n_nodes).astype(np.float64)
    upper = np.tile([terrain.width_m, terrain.height_m, problem.max_agl_m], n_nodes)
    return lower, upper.astype(np.float64)


def nodes_amsl(problem: PlanningProblem, positions: FloatArray) -> FloatArray:
    """(P, 3n) particles -> (P, n, 3) nodes as [x_m, y_m, alt_amsl_m] (float64)."""
    nodes = np.asarray(positions, dtype=np.float64).reshape(positions.shape[0], -1, 3).copy()
    nodes[..., 2] += problem.terrain.height_at(nodes[..., 0], nodes[..., 1])
    return nodes


NodeOrder = Literal["along_track", "as_given"]


def order_along_track(problem: PlanningProblem, nodes: WorkArray) -> WorkArray:
    """(P, n, k) nodes (x, y first) reordered by their projection on the start-goal line.

    A particle's nodes are decoded in this order, so that the same set of points always
    means the same path: a swarm started anywhere in the box does not have to untangle
    loops made by nodes out of sequence."""
    direction = problem.goal_m[:2] - problem.start_m[:2]
    norm = float(np.hypot(*direction))
    ux, uy = (direction / norm) if norm > 0 else (1.0, 0.0)
    along = nodes[..., 0] * nodes.dtype.type(ux) + nodes[..., 1] * nodes.dtype.type(uy)
    count, n_nodes = along.shape
    order = np.argsort(along, axis=1, kind="stable")
    order += (np.arange(count) * n_nodes)[:, None]
    flat = nodes.reshape(count * n_nodes, -1)
    result: WorkArray = flat.take(order.ravel(), axis=0).reshape(nodes.shape)
    return result


def auto_samples_per_segment(problem: PlanningProblem, n_nodes: int) -> int:
    """Interior clearance samples per segment during optimisation: about one every 4 cells of
    the expected segment length, between 3 and 6 (measured on the Christmas Island and
    Jacksboro scenarios: 6 with half-spacing envelope blocks plans best at no measurable cost)."""
    straight_m = float(np.hypot(*(problem.goal_m[:2] - problem.start_m[:2])))
    segment_m = 1.3 * straight_m / (n_nodes + 1)
    cell_m = min(problem.terrain.cell_x_m, problem.terrain.cell_y_m)
    return int(np.clip(math.ceil(segment_m / (4.0 * cell_m)), 3, 6))


class PathCost:
    """The cost of paths through `n_nodes` free nodes; callable on (P, 3n) -> (P,)."""

    def __init__(
        self,
        problem: PlanningProblem,
        n_nodes: int,
        *,
        samples_per_segment: int | None = None,
        turn_coefficient: float = 1.0,
        climb_coefficient: float = 1.0,
        penalty_per_m: float = 100.0,
        penalty_offset: float | None = None,
        precision: Literal["float32", "float64"] = "float32",
        clearance: Literal["envelope", "exact"] = "envelope",
        node_order: NodeOrder = "along_track",
        envelope_block: float = 0.5,
    ) -> None:
        if n_nodes < 1:
            raise ValueError("n_nodes must be at least 1")
        self.problem = problem
        self.n_nodes = n_nodes
        self.n_dims = 3 * n_nodes
        dt = np.float32 if precision == "float32" else np.float64
        self.dtype: type[np.floating] = dt
        samples = samples_per_segment or auto_samples_per_segment(problem, n_nodes)
        self.samples_per_segment = samples
        self.sample_fractions: WorkArray = (np.arange(1, samples + 1) / (samples + 1)).astype(dt)
        self._fractions: WorkArray = (np.arange(samples + 2) / (samples + 1)).astype(dt)
        self.a1 = turn_coefficient
        self.a2 = climb_coefficient
        self.penalty_per_m = penalty_per_m
        straight_m = float(np.linalg.norm(problem.goal_m - problem.start_m))
        self.penalty_offset = (
            penalty_offset if penalty_offset is not None else 10.0 * straight_m + 1000.0
        )
        self.lower, self.upper = search_bounds(problem, n_nodes)
        self.evaluations = 0
        terrain = problem.terrain
        self._flat = terrain.derived(("flat", dt), lambda: terrain.elevation_m.ravel().astype(dt))
        self._inv_cell = (1.0 / terrain.cell_x_m, 1.0 / terrain.cell_y_m)
        self._start = problem.start_m.astype(dt)
        self._goal = problem.goal_m.astype(dt)
        self._has_tops = bool(np.isfinite(problem.threat_top_m).any())
        self._threats = ThreatArrays(
            x_m=problem.threat_x_m.astype(dt),
            y_m=problem.threat_y_m.astype(dt),
            danger_radius_m=problem.danger_radius_m.astype(dt),
            clear_above_m=problem.clear_above_m.astype(dt) if self._has_tops else None,
            margin_m=problem.danger_margin_m,
        )
        self.clearance = clearance
        self.node_order = node_order
        spacing_m = 1.3 * straight_m / (n_nodes + 1) / (samples + 1)
        cell_m = min(terrain.cell_x_m, terrain.cell_y_m)
        block = math.ceil(envelope_block * spacing_m / cell_m)
        self.envelope = terrain.derived(
            ("envelope", block, dt), lambda: TerrainEnvelope.build(terrain, block, dt)
        )
        self._band = self.envelope.shifted(problem.min_agl_m, problem.max_agl_m)
        self._slope_limits = _slope_limits(problem)

    def _slope_violation(self, dz: WorkArray, horizontal: WorkArray) -> FloatArray:
        """(P,) metres by which the segments climb or descend beyond the slope limits."""
        assert self._slope_limits is not None
        climb_tan, descent_tan = self._slope_limits
        excess = np.maximum(dz - self.dtype(climb_tan) * horizontal, 0.0)
        excess += np.maximum(-dz - self.dtype(descent_tan) * horizontal, 0.0)
        result: FloatArray = excess.sum(axis=1).astype(np.float64)
        return result

    def __call__(self, positions: FloatArray) -> FloatArray:
        return self.cost(positions)

    def cost(self, positions: FloatArray) -> FloatArray:
        """(P, 3n) particles -> (P,) penalised cost."""
        return self.breakdown(positions).total

    def breakdown(self, positions: FloatArray) -> CostBreakdown:
        """The four terms, the violation and the penalised total for (P, 3n) particles."""
        count = positions.shape[0]
        self.evaluations += count
        nodes = np.asarray(positions).astype(self.dtype, copy=False).reshape(count, -1, 3)
        if self.node_order == "along_track":
            nodes = order_along_track(self.problem, nodes)
        ground = bilinear(
            self._flat,
            self.problem.terrain.rows,
            self.problem.terrain.cols,
            nodes[..., 0] * self.dtype(self._inv_cell[0]),
            nodes[..., 1] * self.dtype(self._inv_cell[1]),
        )
        width = nodes.shape[1] + 2
        x = np.empty((count, width), self.dtype)
        y = np.empty((count, width), self.dtype)
        z = np.empty((count, width), self.dtype)
        for column, axis in ((x, 0), (y, 1), (z, 2)):
            column[:, 0] = self._start[axis]
            column[:, -1] = self._goal[axis]
            column[:, 1:-1] = nodes[..., axis]
        z[:, 1:-1] += ground
        return self._terms(x, y, z)

    def decode(self, positions: FloatArray) -> FloatArray:
        """(P, 3n) particles -> (P, n, 3) float64 nodes [x_m, y_m, alt_amsl_m] in the order
        this cost flies them."""
        nodes = np.asarray(positions, dtype=np.float64).reshape(positions.shape[0], -1, 3)
        if self.node_order == "along_track":
            nodes = order_along_track(self.problem, nodes)
        return nodes_amsl(self.problem, nodes.reshape(positions.shape[0], -1))

    def path_breakdown(self, paths: FloatArray) -> CostBreakdown:
        """Terms of explicit (P, M, 3) AMSL polylines (M >= 2); F3 uses the interior points."""
        work = np.asarray(paths).astype(self.dtype)
        return self._terms(work[..., 0], work[..., 1], work[..., 2])

    def _terms(self, x: WorkArray, y: WorkArray, z: WorkArray) -> CostBreakdown:
        problem = self.problem
        dx, dy, dz = np.diff(x, axis=1), np.diff(y, axis=1), np.diff(z, axis=1)
        horizontal2 = dx * dx + dy * dy
        horizontal = np.sqrt(horizontal2)
        length = np.sqrt(horizontal2 + dz * dz).sum(axis=1).astype(np.float64)

        cross = dx[:, :-1] * dy[:, 1:] - dy[:, :-1] * dx[:, 1:]
        dot = dx[:, :-1] * dx[:, 1:] + dy[:, :-1] * dy[:, 1:]
        turn = np.arctan2(np.abs(cross), dot).sum(axis=1).astype(np.float64)
        climb = np.arctan2(dz, horizontal)
        climb_change = np.abs(np.diff(climb, axis=1)).sum(axis=1).astype(np.float64)
        smoothness = self.a1 * turn + self.a2 * climb_change

        altitude = _population_std(z[:, 1:-1])

        segments = Segments.of(x, y, z, self._has_tops, (dx, dy, horizontal2))
        threat, collision = threat_terms(self._threats, segments)
        violation = collision + self._clearance_violation(x, y, z, dx, dy, dz)
        if self._slope_limits is not None:
            violation += self._slope_violation(dz, horizontal)

        w1, w2, w3, w4 = problem.weights
        total = w1 * length + w2 * threat + w3 * altitude + w4 * smoothness
        total += np.where(
            violation > 0.0, self.penalty_offset + self.penalty_per_m * violation, 0.0
        )
        return CostBreakdown(total, length, threat, altitude, smoothness, violation)

    def _clearance_violation(
        self,
        x: WorkArray,
        y: WorkArray,
        z: WorkArray,
        dx: WorkArray,
        dy: WorkArray,
        dz: WorkArray,
    ) -> FloatArray:
        """Sum of AGL-band violation (m) at the samples of every segment, (P,).

        Samples: both ends and `samples_per_segment` interior points. With the envelope, the
        blocks of consecutive samples cover the whole segment (the end points' blocks cover
        the gaps next to the free nodes); the start and the goal, fixed and valid, are left out
        (their blocks would charge every particle alike). Works on (samples, P * S) arrays."""
        count, segments = dx.shape
        t = self._fractions[:, None]
        sz = t * dz.reshape(-1)
        sz += np.ascontiguousarray(z[:, :-1]).reshape(-1)
        if self.clearance == "exact":
            sx = t * dx.reshape(-1)
            sx += np.ascontiguousarray(x[:, :-1]).reshape(-1)
            sy = t * dy.reshape(-1)
            sy += np.ascontiguousarray(y[:, :-1]).reshape(-1)
            ground = self.problem.terrain.height_at(sx, sy).astype(self.dtype)
            floor = ground + self.dtype(self.problem.min_agl_m)
            ceiling = ground + self.dtype(self.problem.max_agl_m)
        else:
            floor, ceiling = self._band.lookup_segments(
                x[:, :-1], y[:, :-1], dx, dy, t, gaps=self.samples_per_segment + 1
            )
        below = np.subtract(floor, sz, out=floor)
        np.maximum(below, 0.0, out=below)
        above = np.subtract(sz, ceiling, out=sz)
        np.maximum(above, 0.0, out=above)
        below += above
        below[0, ::segments] = 0.0  # the start
        below[-1, segments - 1 :: segments] = 0.0  # the goal
        return _per_path_sum(below.reshape(-1, count, segments))


def _slope_limits(problem: PlanningProblem) -> tuple[float, float] | None:
    """tan of the steepest climb and descent, None with no limit (an unlimited direction gets
    a huge finite slope: inf times a zero horizontal length would be NaN)."""
    if problem.max_climb_deg is None and problem.max_descent_deg is None:
        return None

    def tan_of(limit_deg: float | None) -> float:
        return 1e30 if limit_deg is None else math.tan(math.radians(limit_deg))

    return tan_of(problem.max_climb_deg), tan_of(problem.max_descent_deg)


def _population_std(values: WorkArray) -> FloatArray:
    """(P, n) -> (P,) float64 standard deviation over each row (0 for empty rows); written out
    because np.std's overhead dominates at this size."""
    count, width = values.shape
    if width == 0:
        return np.zeros(count)
    mean = values.sum(axis=1) * (1.0 / width)
    deviation = values - mean[:, None]
    deviation *= deviation
    result: FloatArray = np.sqrt(deviation.sum(axis=1) * (1.0 / width)).astype(np.float64)
    return result


def _per_path_sum(values: WorkArray) -> FloatArray:
    """(L, P, S) -> (P,) float64 sums (in the working precision, then widened)."""
    result: FloatArray = values.sum(axis=0).sum(axis=1).astype(np.float64)
    return result
