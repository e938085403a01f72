"""`plan(problem, options)`: optimise, smooth and verify one path; the result has a status.

The product's `ipso` seeds a share of its initial swarm from a coarse search of the free space
(`gcs_planner.planning.seeding.coarse_seed_positions`); `PlanOptions(paper_faithful=True)` or
`seeding=False` turns that off. When the verified path of the product's planner fails, or its
best particle still carries a violation, it plans once more with twice the nodes
(`refine_nodes`): segments too long for straight lines to follow the terrain within the AGL band
are the usual cause, and shorter segments are the remedy. The better run is kept, and
`PlanResult.attempts` says that a retry happened, why, and what each run cost.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from gcs_planner.planning import defaults
from gcs_planner.planning.cost import FloatArray, NodeOrder, PathCost
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.feasibility import PathCheck, PathChecker
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.repair import repair_altitude
from gcs_planner.planning.result import CostTerms, PlanAttempt, PlannerStatus, PlanResult
from gcs_planner.planning.seeding import (
    better_flying_seed,
    coarse_seed_positions,
    envelope_rejects_flying_seeds,
)
from gcs_planner.planning.seeds import SeedSource
from gcs_planner.planning.smoothing import SmoothingKind, smooth_path
from gcs_planner.planning.swarm import ALGORITHMS, Progress, SwarmSettings, run_swarm

FALLBACKS: dict[str, tuple[SmoothingKind, ...]] = {
    "cubic": ("pchip", "none"),
    "pchip": ("none",),
    "none": (),
}

__all__ = ["CostTerms", "PlanAttempt", "PlanOptions", "PlanResult", "PlannerStatus", "plan"]


@dataclass(frozen=True)
class PlanOptions:
    """What to run. `swarm` overrides any `SwarmSettings` field (w_max, cauchy_beta, ...).

    `paper_faithful=True` turns off what goes beyond the paper's optimiser: the coarse-search
    seeding and the small altitude repair of the verified path. `node_order` is part of how a
    particle is read as a path and applies to every variant alike: "along_track" sorts the
    nodes along the start-goal line, "as_given" flies them in particle order (a literal
    reading), "auto" sorts unless the best seed doubles back. `seed_source` replaces the coarse
    search (tests, benchmarks)."""

    algorithm: str = "ipso"
    particles: int = defaults.PARTICLES
    iterations: int = defaults.ITERATIONS
    nodes: int = defaults.NODES
    seed: int = defaults.SEED
    paper_faithful: bool = False
    seeding: bool | None = None  # None: on for ipso unless paper_faithful
    seed_fraction: float = 0.1
    seed_source: SeedSource | None = None
    smoothing: SmoothingKind = "cubic"
    samples_per_segment: int | None = None
    penalty_per_m: float = 100.0
    turn_coefficient: float = 1.0
    climb_coefficient: float = 1.0
    node_order: NodeOrder | Literal["auto"] = "auto"
    envelope_block: float = 0.5  # envelope base block, as a share of the sample spacing
    # the optimiser's terrain check; "auto": the envelope, unless it rejects every seed while
    # some seed flies as seeded (seeding.envelope_rejects_flying_seeds), then exact
    clearance: Literal["envelope", "exact", "auto"] = "auto"
    altitude_repair: bool | None = None  # None: on unless paper_faithful
    repair_fraction: float = 0.1  # largest repair, as a share of the AGL band
    refine_nodes: bool | None = None  # None: on unless paper_faithful
    max_refined_nodes: int = 40  # no refinement beyond this many nodes
    swarm: Mapping[str, Any] = field(default_factory=dict)

    def uses_seeding(self) -> bool:
        if self.seeding is not None:
            return self.seeding
        return self.algorithm == "ipso" and not self.paper_faithful

    def uses_repair(self) -> bool:
        if self.altitude_repair is not None:
            return self.altitude_repair
        return not self.paper_faithful

    def uses_refinement(self) -> bool:
        if self.refine_nodes is not None:
            return self.refine_nodes
        return not self.paper_faithful

    def swarm_settings(self) -> SwarmSettings:
        base = SwarmSettings(particles=self.particles, iterations=self.iterations)
        try:
            return dataclasses.replace(base, **dict(self.swarm))
        except TypeError as exc:
            raise ScenarioError("options.swarm", str(exc)) from None

    def validate(self) -> None:
        if self.algorithm not in ALGORITHMS:
            names = ", ".join(sorted(ALGORITHMS))
            raise ScenarioError("options.algorithm", f"unknown {self.algorithm!r}; use {names}")
        for name, least in (
            ("particles", defaults.MIN_PARTICLES),
            ("iterations", defaults.MIN_ITERATIONS),
            ("nodes", defaults.MIN_NODES),
        ):
            if getattr(self, name) < least:
                raise ScenarioError(f"options.{name}", f"must be at least {least}")
        if not defaults.MIN_SEED <= self.seed <= defaults.MAX_SEED:
            raise ScenarioError(
                "options.seed", f"must be in [{defaults.MIN_SEED}, {defaults.MAX_SEED}]"
            )
        if not 0.0 <= self.seed_fraction <= 1.0:
            raise ScenarioError("options.seed_fraction", "must be in [0, 1]")


def _path_cost(
    problem: PlanningProblem,
    options: PlanOptions,
    order: NodeOrder,
    clearance: Literal["envelope", "exact"] | None = None,
) -> PathCost:
    if clearance is None:
        clearance = "exact" if options.clearance == "exact" else "envelope"
    return PathCost(
        problem,
        options.nodes,
        samples_per_segment=options.samples_per_segment,
        turn_coefficient=options.turn_coefficient,
        climb_coefficient=options.climb_coefficient,
        penalty_per_m=options.penalty_per_m,
        node_order=order,
        envelope_block=options.envelope_block,
        clearance=clearance,
    )


def _resolve_order(
    problem: PlanningProblem, options: PlanOptions, seeds: FloatArray | None
) -> NodeOrder:
    """ "auto": along the track, unless the best seed (the coarse search's route, read as given)
    doubles back along the start-goal line: sorting would scramble that route."""
    if options.node_order != "auto":
        return options.node_order
    if seeds is None or len(seeds) == 0:
        return "along_track"
    probe = _path_cost(problem, options, "as_given")
    best = seeds[int(np.argmin(probe(seeds)))].reshape(-1, 3)
    direction = problem.goal_m[:2] - problem.start_m[:2]
    along = np.concatenate([[0.0], (best[:, :2] - problem.start_m[:2]) @ direction])
    monotone = bool((np.diff(along) >= -1e-9 * max(1.0, float(direction @ direction))).all())
    return "along_track" if monotone else "as_given"


MAX_PATH_SAMPLES = 200_000


def _sample_step_m(cell_step_m: float, polyline: FloatArray) -> float:
    """Half a cell, unless that would sample the polyline more than `MAX_PATH_SAMPLES` times (tiny
    cells under a long climb): the verdict is exact leg by leg whatever the spacing, so the
    spacing only shapes the spline and the cost of checking it."""
    length_m = float(np.linalg.norm(np.diff(polyline, axis=0), axis=1).sum())
    return max(cell_step_m, length_m / MAX_PATH_SAMPLES)


def _verified_path(
    problem: PlanningProblem, options: PlanOptions, polyline: FloatArray
) -> tuple[FloatArray, PathCheck, float]:
    """The first candidate that passes the dense check: the spline, a shape-preserving spline,
    the polyline, each also after a small altitude repair (when enabled); else the spline and
    its failed check. Returns (path, check, metres of altitude repair)."""
    checker = PathChecker(problem)
    band_m = problem.max_agl_m - problem.min_agl_m
    max_change_m = options.repair_fraction * band_m if options.uses_repair() else 0.0
    first: tuple[FloatArray, PathCheck] | None = None
    step_m = _sample_step_m(checker.max_step_m, polyline)
    for kind in (options.smoothing, *FALLBACKS[options.smoothing]):
        path = smooth_path(polyline, step_m, kind)
        check = checker.check(path)
        if check.feasible:
            return path, check, 0.0
        if first is None:
            first = (path, check)
        repaired = repair_altitude(problem, path, max_change_m) if max_change_m > 0 else None
        if repaired is not None:
            repaired_check = checker.check(repaired[0])
            if repaired_check.feasible:
                return repaired[0], repaired_check, repaired[1]
    assert first is not None
    return first[0], first[1], 0.0


BestPath = Callable[[FloatArray], None]  # the current best (n, 3) nodes [x_m, y_m, alt_amsl_m]


def plan(
    problem: PlanningProblem,
    options: PlanOptions,
    progress: Progress | None = None,
    best_path: BestPath | None = None,
) -> PlanResult:
    """Optimise `options.nodes` free nodes, smooth, verify exactly. When the verified path
    fails, or the optimiser's best particle still carries a violation, and
    `options.uses_refinement()`, plan once more with twice the nodes (at most
    `max_refined_nodes`) and keep the better of the two runs (feasible first, then the lower
    optimiser cost); `attempts` lists both with why the retry happened, and the wall time and
    evaluations are those of both runs. Exceptions raised by
    `progress(iteration, iterations, best_cost)` propagate. `best_path(nodes)`, when given,
    receives the swarm leader's decoded free nodes ((n, 3), in flight order) every iteration."""
    options.validate()
    first = _plan_once(problem, options, progress, best_path)
    reason = _retry_reason(first, options)
    if not reason:
        return dataclasses.replace(first, attempts=[_attempt(first)])
    refined_options = dataclasses.replace(options, nodes=_refined_nodes(options))
    refined = _plan_once(problem, refined_options, progress, best_path)
    kept = min((first, refined), key=_rank)
    return dataclasses.replace(
        kept,
        runtime_s=first.runtime_s + refined.runtime_s,
        evaluations=first.evaluations + refined.evaluations,
        cost_eval_s=first.cost_eval_s + refined.cost_eval_s,
        attempts=[_attempt(first, reason), _attempt(refined)],
    )


def _refined_nodes(options: PlanOptions) -> int:
    return min(2 * options.nodes, options.max_refined_nodes)


def _retry_reason(result: PlanResult, options: PlanOptions) -> str:
    """Why a run with more nodes should follow this one ("" when none should)."""
    if not options.uses_refinement() or _refined_nodes(options) <= options.nodes:
        return ""
    if not result.feasible:
        first_reason = f" ({result.reasons[0]})" if result.reasons else ""
        return f"the verified path with {result.nodes} nodes is infeasible{first_reason}"
    if result.cost is not None and result.cost.optimiser_violation > 0.0:
        return (
            f"the best particle with {result.nodes} nodes still carries a "
            f"{result.cost.optimiser_violation:.2f} m violation"
        )
    return ""


def _rank(result: PlanResult) -> tuple[bool, float]:
    """Feasible before infeasible, then the lower optimiser cost."""
    return not result.feasible, result.cost.total if result.cost is not None else math.inf


def _attempt(result: PlanResult, retry_reason: str = "") -> PlanAttempt:
    cost = result.cost
    return PlanAttempt(
        nodes=result.nodes,
        cost=cost.total if cost is not None else math.nan,
        feasible=result.feasible,
        violation_m=cost.violation if cost is not None else math.nan,
        retry_reason=retry_reason,
    )


def _initial_seeds(
    problem: PlanningProblem, options: PlanOptions, rng: np.random.Generator
) -> FloatArray | None:
    """(m, 3n) seed particles from the seed source, or None when seeding is off."""
    if not options.uses_seeding():
        return None
    count = round(options.seed_fraction * options.particles)
    if count <= 0:
        return None
    source = options.seed_source or coarse_seed_positions
    seeds = np.asarray(source(problem, options.nodes, count, rng), dtype=np.float64)
    if seeds.ndim != 2 or seeds.shape[1] != 3 * options.nodes:
        raise ValueError(f"seed source returned shape {seeds.shape}, not (m, {3 * options.nodes})")
    return seeds


class _TimedCost:
    """The swarm's cost, timing its calls: `PlanResult.cost_eval_s` is what benchmarks read to
    split a run into cost evaluation and everything else."""

    def __init__(self, cost: PathCost) -> None:
        self.cost = cost
        self.seconds = 0.0

    def __call__(self, positions: FloatArray) -> FloatArray:
        started = time.perf_counter()
        try:
            return self.cost(positions)
        finally:
            self.seconds += time.perf_counter() - started


def _plan_once(
    problem: PlanningProblem,
    options: PlanOptions,
    progress: Progress | None,
    best_path: BestPath | None = None,
) -> PlanResult:
    settings = options.swarm_settings()
    started = time.perf_counter()
    rng = np.random.default_rng(options.seed)
    seeds = _initial_seeds(problem, options, rng)
    order = _resolve_order(problem, options, seeds)
    cost = _path_cost(problem, options, order)
    if options.clearance == "auto" and envelope_rejects_flying_seeds(problem, cost, seeds):
        cost = _path_cost(problem, options, order, "exact")
    timed_cost = _TimedCost(cost)
    outcome = run_swarm(
        timed_cost,
        cost.lower,
        cost.upper,
        ALGORITHMS[options.algorithm](settings),
        settings,
        rng,
        seed_positions=seeds,
        progress=progress,
        on_leader=_decoded(cost, best_path) if best_path is not None else None,
    )
    best = outcome.best_position[None, :]
    nodes = cost.decode(best)[0]
    polyline = np.vstack([problem.start_m, nodes, problem.goal_m])
    path, check, repaired_m = _verified_path(problem, options, polyline)
    terms = cost.breakdown(best)
    flying = better_flying_seed(problem, cost, seeds, polyline, check.feasible)
    if flying is not None:  # a seed that flies as it stands beats the optimised path
        nodes, polyline = flying, np.vstack([problem.start_m, flying, problem.goal_m])
        path, check, repaired_m = _verified_path(problem, options, polyline)
        terms = cost.path_breakdown(polyline[None])
    return PlanResult(
        status=PlannerStatus.FEASIBLE if check.feasible else PlannerStatus.INFEASIBLE,
        algorithm=options.algorithm,
        seed=options.seed,
        runtime_s=time.perf_counter() - started,
        cost=CostTerms.from_breakdown(terms, check.violation_m),
        nodes_local=nodes,
        path_local=path,
        min_agl_m=check.min_agl_m,
        max_agl_m=check.max_agl_m,
        min_threat_clearance_m=check.min_threat_clearance_m,
        history=outcome.history,
        reasons=check.reasons,
        altitude_repair_m=repaired_m,
        particles=options.particles,
        iterations=options.iterations,
        nodes=options.nodes,
        seeded=seeds is not None,
        evaluations=outcome.evaluations,
        cost_eval_s=timed_cost.seconds,
        parameters=_parameters(options, settings, cost, seeded=seeds is not None),
    )


def _parameters(
    options: PlanOptions, settings: SwarmSettings, cost: PathCost, *, seeded: bool
) -> dict[str, Any]:
    """Every setting the run used, for the report."""
    return {
        **dataclasses.asdict(settings),
        "paper_faithful": options.paper_faithful,
        "seed_fraction": options.seed_fraction if seeded else 0.0,
        "node_order": cost.node_order,
        "smoothing": options.smoothing,
        "samples_per_segment": cost.samples_per_segment,
        "penalty_per_m": cost.penalty_per_m,
        "penalty_offset": cost.penalty_offset,
        "turn_coefficient": options.turn_coefficient,
        "climb_coefficient": options.climb_coefficient,
    }


def _decoded(cost: PathCost, best_path: BestPath) -> Callable[[FloatArray], None]:
    def on_leader(position: FloatArray) -> None:
        best_path(cost.decode(position[None, :])[0])

    return on_leader


def plan_or_invalid(
    problem_factory: Callable[[], PlanningProblem],
    options: PlanOptions,
    progress: Progress | None = None,
) -> PlanResult:
    """Build the problem and plan; a ScenarioError becomes a result with its invalid status."""
    try:
        problem = problem_factory()
    except ScenarioError as error:
        return PlanResult.invalid(error, options.algorithm, options.seed)
    return plan(problem, options, progress)
