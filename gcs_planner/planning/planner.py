"""`plan(problem, options)`: optimise, smooth and verify one path; the result has a status.

The product's `ipso` seeds a share of its initial swarm from a coarse search of the free space
(`gcs_planner.planning.seeding.coarse_seed_positions` when present, else a straight-line seed
source); `PlanOptions(paper_faithful=True)` or `seeding=False` turns that off.
"""

from __future__ import annotations

import dataclasses
import importlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gcs_planner.planning.cost import FloatArray, NodeOrder, PathCost
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.problem import PlanningProblem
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

    `paper_faithful=True` turns off what goes beyond the paper's optimiser (the coarse-search
    seeding); `node_order` is part of how a particle is read as a path and applies to every
    variant alike ("as_given" flies the nodes in particle order, as a literal reading would).
    `seed_source` replaces the coarse search (tests, benchmarks)."""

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
    node_order: NodeOrder = "along_track"
    swarm: Mapping[str, Any] = field(default_factory=dict)

    def uses_seeding(self) -> bool:
        if self.seeding is not None:
            return self.seeding
        return self.algorithm == "ipso" and not self.paper_faithful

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


def plan(
    problem: PlanningProblem, options: PlanOptions, progress: Progress | None = None
) -> PlanResult:
    """Optimise `options.nodes` free nodes, smooth, verify densely; exceptions raised by
    `progress(iteration, iterations, best_cost)` propagate."""
    options.validate()
    settings = options.swarm_settings()
    started = time.perf_counter()
    rng = np.random.default_rng(options.seed)
    cost = PathCost(
        problem,
        options.nodes,
        samples_per_segment=options.samples_per_segment,
        turn_coefficient=options.turn_coefficient,
        climb_coefficient=options.climb_coefficient,
        penalty_per_m=options.penalty_per_m,
        node_order=options.node_order,
    )
    seeds: FloatArray | None = None
    if options.uses_seeding():
        count = round(options.seed_fraction * options.particles)
        if count > 0:
            source = options.seed_source or default_seed_source()
            seeds = np.asarray(source(problem, options.nodes, count, rng), dtype=np.float64)
            if seeds.ndim != 2 or seeds.shape[1] != cost.n_dims:
                raise ValueError(
                    f"seed source returned shape {seeds.shape}, not (m, {cost.n_dims})"
                )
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
    checker = PathChecker(problem)
    path = smooth_path(polyline, checker.max_step_m, options.smoothing)
    check = checker.check(path)
    # A spline may cut what the optimised polyline cleared: then try a shape-preserving one,
    # then the polyline itself; the first that passes the dense check is flown.
    for fallback_kind in FALLBACKS[options.smoothing]:
        if check.feasible:
            break
        fallback = smooth_path(polyline, checker.max_step_m, fallback_kind)
        fallback_check = checker.check(fallback)
        if fallback_check.feasible:
            path, check = fallback, fallback_check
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
        particles=options.particles,
        iterations=options.iterations,
        nodes=options.nodes,
        seeded=seeds is not None,
        evaluations=outcome.evaluations,
        parameters={
            **dataclasses.asdict(settings),
            "paper_faithful": options.paper_faithful,
            "seed_fraction": options.seed_fraction if seeds is not None else 0.0,
            "node_order": options.node_order,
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
