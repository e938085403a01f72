"""The paper's Table 2 experiment: seeded runs of every variant on one scenario, summarised.

Variants (`VARIANTS`): the four paper-faithful algorithms (`pso`, `ldwpso`, `cpso`, `ipso` with
`paper_faithful=True`: no product extras), the ablation (paper-faithful IPSO without chaos
initialisation, without the adaptive parameters, without Cauchy mutation) and the product's
default `ipso` (with its coarse-search seeding), also with the seeding turned off. Run r of
every variant uses seed `seed0 + r`.

Columns: mean running time (s, `PlanResult.runtime_s`), variance of the final fitness (sample
variance, ddof = 1), best and mean final fitness (the optimised cost F incl. any penalty),
feasible-run rate, mean iteration at which a run first came within 1 % of its own final best,
and the median ratio of the 3-D length of the flown path to the visibility bound (feasible runs).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from gcs_planner.planning.planner import PlanOptions, PlanResult, plan
from gcs_planner.planning.problem import PlanningProblem


@dataclass(frozen=True)
class Variant:
    """A row of the table: a name, a group ("paper", "ablation", "product") and plan options."""

    name: str
    group: str
    algorithm: str
    paper_faithful: bool = True
    swarm: dict[str, Any] = field(default_factory=dict)
    seeding: bool | None = None  # None: the planner's default for the algorithm

    def options(self, particles: int, iterations: int, nodes: int, seed: int) -> PlanOptions:
        return PlanOptions(
            algorithm=self.algorithm,
            particles=particles,
            iterations=iterations,
            nodes=nodes,
            seed=seed,
            paper_faithful=self.paper_faithful,
            seeding=self.seeding,
            swarm=dict(self.swarm),
        )


PAPER_VARIANTS = (
    Variant("pso", "paper", "pso"),
    Variant("ldwpso", "paper", "ldwpso"),
    Variant("cpso", "paper", "cpso"),
    Variant("ipso", "paper", "ipso"),
)
ABLATION_VARIANTS = (
    Variant("ipso without chaos init", "ablation", "ipso", swarm={"chaos_init": False}),
    Variant("ipso without adaptive w, c1, c2", "ablation", "ipso", swarm={"adaptive": False}),
    Variant("ipso without Cauchy mutation", "ablation", "ipso", swarm={"mutation": False}),
)
PRODUCT_VARIANTS = (
    Variant("ipso (product default)", "product", "ipso", paper_faithful=False),
    Variant("ipso (product, seeding off)", "product", "ipso", paper_faithful=False, seeding=False),
)
VARIANTS = PAPER_VARIANTS + ABLATION_VARIANTS + PRODUCT_VARIANTS


@dataclass(frozen=True)
class RunRecord:
    """One run's figures (the full result is kept only for the best run of each variant)."""

    seed: int
    runtime_s: float
    fitness: float
    feasible: bool
    iterations_to_1pct: int
    length_m: float
    history: list[float]


@dataclass
class VariantSummary:
    variant: Variant
    runs: list[RunRecord]
    best_result: PlanResult
    bound_m: float

    @property
    def mean_runtime_s(self) -> float:
        return statistics.fmean(r.runtime_s for r in self.runs)

    @property
    def fitness_variance(self) -> float:
        values = [r.fitness for r in self.runs]
        return statistics.variance(values) if len(values) > 1 else 0.0

    @property
    def best_fitness(self) -> float:
        return min(r.fitness for r in self.runs)

    @property
    def mean_fitness(self) -> float:
        return statistics.fmean(r.fitness for r in self.runs)

    @property
    def feasible_rate(self) -> float:
        return sum(r.feasible for r in self.runs) / len(self.runs)

    @property
    def mean_iterations_to_1pct(self) -> float:
        return statistics.fmean(r.iterations_to_1pct for r in self.runs)

    @property
    def median_bound_ratio(self) -> float:
        """Median 3-D length / visibility bound over the feasible runs (NaN if none)."""
        ratios = [r.length_m / self.bound_m for r in self.runs if r.feasible]
        return statistics.median(ratios) if ratios and self.bound_m > 0 else math.nan

    def mean_history(self) -> list[float]:
        """Best fitness per iteration, averaged over the runs."""
        count = min(len(r.history) for r in self.runs)
        return [statistics.fmean(r.history[k] for r in self.runs) for k in range(count)]


def iterations_to_within(history: Sequence[float], fraction: float = 0.01) -> int:
    """First iteration (1-based) whose best is within `fraction` of the final best (0: none)."""
    if not history:
        return 0
    final = history[-1]
    limit = final + fraction * abs(final)
    for k, value in enumerate(history, start=1):
        if value <= limit:
            return k
    return len(history)


Progress = Callable[[str, int, int], None]


def run_variant(
    problem: PlanningProblem,
    variant: Variant,
    runs: int,
    budget: tuple[int, int, int],
    bound_m: float,
    seed0: int = 0,
    progress: Progress | None = None,
) -> VariantSummary:
    """`runs` seeded runs of one variant; budget is (particles, iterations, nodes)."""
    if runs < 1:
        raise ValueError("runs: must be at least 1")
    particles, iterations, nodes = budget
    records: list[RunRecord] = []
    best: PlanResult | None = None
    for run in range(runs):
        seed = seed0 + run
        result = plan(problem, variant.options(particles, iterations, nodes, seed))
        fitness = result.cost.total if result.cost is not None else math.inf
        records.append(
            RunRecord(
                seed=seed,
                runtime_s=result.runtime_s,
                fitness=fitness,
                feasible=result.feasible,
                iterations_to_1pct=iterations_to_within(result.history),
                length_m=result.path_length_m,
                history=list(result.history),
            )
        )
        if best is None or _better(result, best):
            best = result
        if progress is not None:
            progress(variant.name, run + 1, runs)
    assert best is not None
    return VariantSummary(variant, records, best, bound_m)


def _better(a: PlanResult, b: PlanResult) -> bool:
    """Feasible first, then lower fitness."""
    cost_a = a.cost.total if a.cost is not None else math.inf
    cost_b = b.cost.total if b.cost is not None else math.inf
    return (not a.feasible, cost_a) < (not b.feasible, cost_b)


COLUMNS = (
    "Algorithm",
    "Average running time /s",
    "Variance of fitness",
    "Optimal fitness",
    "Average fitness",
    "Feasible runs",
    "Iterations to 1 % of final best",
    "Median 3-D length / bound",
)


def _fmt(value: float, digits: int = 2) -> str:
    return "n/a" if math.isnan(value) else f"{value:.{digits}f}"


def markdown_table(summaries: Sequence[VariantSummary]) -> str:
    """The summaries as one markdown table with `COLUMNS`."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for s in summaries:
        cells = [
            s.variant.name,
            _fmt(s.mean_runtime_s, 3),
            _fmt(s.fitness_variance),
            _fmt(s.best_fitness),
            _fmt(s.mean_fitness),
            f"{s.feasible_rate:.0%} ({sum(r.feasible for r in s.runs)}/{len(s.runs)})",
            _fmt(s.mean_iterations_to_1pct, 1),
            _fmt(s.median_bound_ratio, 4),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
