"""`plan(problem, options)`: optimise, smooth and verify one path; the result has a status.

The product's `ipso` seeds a share of its initial swarm from a coarse search of the free space
(`gcs_planner.planning.seeding.coarse_seed_positions` when present, else a straight-line seed
source); `PlanOptions(paper_faithful=True)` or `seeding=False` turns that off. When the verified
path of the product's planner fails, it plans once more with twice the nodes (`refine_nodes`):
segments too long for straight lines to follow the terrain within the AGL band are the usual
cause, and shorter segments are the remedy; the result reports the nodes it used.
"""

from __future__ import annotations

import dataclasses
import importlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from gcs_planner.planning.cost import FloatArray, NodeOrder, PathCost
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.feasibility import PathCheck, PathChecker
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.repair import repair_altitude
from gcs_planner.planning.result import CostTerms, PlanResult, PlanStatus
from gcs_planner.planning.seeds import SeedSource, straight_line_seeds
from gcs_planner.planning.smoothing import SmoothingKind, smooth_path
from gcs_planner.planning.swarm import ALGORITHMS, Progress, SwarmSettings, run_swarm

FALLBACKS: dict[str, tuple[SmoothingKind, ...]] = {
    "cubic": ("pchip", "none"),
    "pchip": ("none",),
    "none": (),
}

__all__ = ["CostTerms", "PlanOptions", "PlanResult", "PlanStatus", "plan"]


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
    particles: int = 500
    iterations: int = 200
    nodes: int = 20
    seed: int = 1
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
        for name in ("particles", "iterations", "nodes"):
            if getattr(self, name) < 1:
                raise ScenarioError(f"options.{name}", "must be at least 1")
        if self.seed < 0:
            raise ScenarioError("options.seed", "must be >= 0")
        if not 0.0 <= self.seed_fraction <= 1.0:
            raise ScenarioError("options.seed_fraction", "must be in [0, 1]")


def default_seed_source() -> SeedSource:
    """The coarse-search seeding when its module exists, else straight-line seeds."""
    try:
        module = importlib.import_module("gcs_planner.planning.seeding")
    except ImportError:
        return straight_line_seeds
    source: SeedSource = module.coarse_seed_positions
    return source


def _path_cost(problem: PlanningProblem, options: PlanOptions, order: NodeOrder) -> PathCost:
    return PathCost(
        problem,
        options.nodes,
        samples_per_segment=options.samples_per_segment,
        turn_coefficient=options.turn_coefficient,
        climb_coefficient=options.climb_coefficient,
        penalty_per_m=options.penalty_per_m,
        node_order=order,
        envelope_block=options.envelope_block,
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
    for kind in (options.smoothing, *FALLBACKS[options.smoothing]):
        path = smooth_path(polyline, checker.max_step_m, kind)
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


def plan(
    problem: PlanningProblem, options: PlanOptions, progress: Progress | None = None
) -> PlanResult:
    """Optimise `options.nodes` free nodes, smooth, verify densely; when that path fails and
    `options.uses_refinement()`, plan again with twice the nodes (at most
    `max_refined_nodes`) and return that result, with the wall time and evaluations of both
    runs. Exceptions raised by `progress(iteration, iterations, best_cost)` propagate."""
    options.validate()
    result = _plan_once(problem, options, progress)
    refined_nodes = min(2 * options.nodes, options.max_refined_nodes)
    if result.feasible or not options.uses_refinement() or refined_nodes <= options.nodes:
        return result
    refined = _plan_once(problem, dataclasses.replace(options, nodes=refined_nodes), progress)
    return dataclasses.replace(
        refined,
        runtime_s=result.runtime_s + refined.runtime_s,
        evaluations=result.evaluations + refined.evaluations,
        parameters={**refined.parameters, "refined_from_nodes": options.nodes},
    )


def _plan_once(
    problem: PlanningProblem, options: PlanOptions, progress: Progress | None
) -> PlanResult:
    settings = options.swarm_settings()
    started = time.perf_counter()
    rng = np.random.default_rng(options.seed)
    seeds: FloatArray | None = None
    if options.uses_seeding():
        count = round(options.seed_fraction * options.particles)
        if count > 0:
            source = options.seed_source or default_seed_source()
            seeds = np.asarray(source(problem, options.nodes, count, rng), dtype=np.float64)
            if seeds.ndim != 2 or seeds.shape[1] != 3 * options.nodes:
                raise ValueError(
                    f"seed source returned shape {seeds.shape}, not (m, {3 * options.nodes})"
                )
    cost = _path_cost(problem, options, _resolve_order(problem, options, seeds))
    strategy = ALGORITHMS[options.algorithm](settings)
    outcome = run_swarm(
        cost,
        cost.lower,
        cost.upper,
        strategy,
        settings,
        rng,
        seed_positions=seeds,
        progress=progress,
    )
    best = outcome.best_position[None, :]
    terms = cost.breakdown(best)
    nodes = cost.decode(best)[0]
    polyline = np.vstack([problem.start_m, nodes, problem.goal_m])
    path, check, repaired_m = _verified_path(problem, options, polyline)
    runtime_s = time.perf_counter() - started
    return PlanResult(
        status=PlanStatus.FEASIBLE if check.feasible else PlanStatus.INFEASIBLE,
        feasible=check.feasible,
        algorithm=options.algorithm,
        seed=options.seed,
        runtime_s=runtime_s,
        cost=CostTerms.from_breakdown(terms),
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
        parameters={
            **dataclasses.asdict(settings),
            "paper_faithful": options.paper_faithful,
            "seed_fraction": options.seed_fraction if seeds is not None else 0.0,
            "node_order": cost.node_order,
            "smoothing": options.smoothing,
            "samples_per_segment": cost.samples_per_segment,
            "penalty_per_m": cost.penalty_per_m,
            "penalty_offset": cost.penalty_offset,
            "turn_coefficient": options.turn_coefficient,
            "climb_coefficient": options.climb_coefficient,
        },
    )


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
