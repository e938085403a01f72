"""`run_table2`: the whole Table 2 experiment on one scenario, written to a folder.

Writes `table2.md` (the tables, the scenario, the budget) and the figures `figure2_convergence.png`,
`figure3_top_view.png`, `figure_ipso_3d.png` (paper-faithful IPSO), with the product rows
`figure_product_ipso_3d.png`, with the ablation `figure2_ablation.png`, and every run's figures
in `table2_runs.json` into `out_dir`, and returns the markdown.
"""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gcs_planner.benchmarks.figures import convergence_figure, top_view_figure, view_3d_figure
from gcs_planner.benchmarks.scenarios import BenchScenario
from gcs_planner.benchmarks.table2 import (
    ABLATION_VARIANTS,
    PAPER_VARIANTS,
    PRODUCT_VARIANTS,
    Progress,
    Variant,
    VariantSummary,
    markdown_table,
    run_variant,
)
from gcs_planner.planning.seeding import problem_bound

FIGURE2 = "figure2_convergence.png"
FIGURE3 = "figure3_top_view.png"
FIGURE_3D = "figure_ipso_3d.png"
FIGURE_PRODUCT_3D = "figure_product_ipso_3d.png"
FIGURE2_ABLATION = "figure2_ablation.png"
TABLE = "table2.md"
RUNS_JSON = "table2_runs.json"


@dataclass
class Table2Report:
    markdown: str
    bound_m: float
    summaries: list[VariantSummary]
    files: list[Path] = field(default_factory=list)


def run_table2(
    bench: BenchScenario,
    out_dir: Path,
    runs: int = 50,
    budget: tuple[int, int, int] = (500, 200, 20),
    seed0: int = 0,
    ablation: bool = True,
    product: bool = True,
    progress: Progress | None = None,
) -> Table2Report:
    """Run the paper's four variants (and the ablation and the product's ipso) `runs` times."""
    out_dir.mkdir(parents=True, exist_ok=True)
    problem = bench.problem
    bound = problem_bound(problem)
    variants: list[Variant] = list(PAPER_VARIANTS)
    if ablation:
        variants += ABLATION_VARIANTS
    if product:
        variants += PRODUCT_VARIANTS
    summaries = [
        run_variant(problem, v, runs, budget, bound.length_m, seed0, progress) for v in variants
    ]
    paper = [s for s in summaries if s.variant.group == "paper"]
    files = [
        convergence_figure(
            paper + [s for s in summaries if s.variant == PRODUCT_VARIANTS[0]],
            out_dir / FIGURE2,
        ),
        top_view_figure(problem, paper, out_dir / FIGURE3, bound),
        view_3d_figure(problem, paper[-1], out_dir / FIGURE_3D),
    ]
    files += [
        view_3d_figure(problem, s, out_dir / FIGURE_PRODUCT_3D)
        for s in summaries
        if s.variant == PRODUCT_VARIANTS[0]
    ]
    ablated = [s for s in summaries if s.variant.group == "ablation"]
    if ablated:
        files.append(convergence_figure([paper[-1], *ablated], out_dir / FIGURE2_ABLATION))
    markdown = _document(bench, summaries, bound.length_m, runs, budget, seed0)
    table = out_dir / TABLE
    table.write_text(markdown + "\n", encoding="utf-8")
    records = out_dir / RUNS_JSON
    records.write_text(json.dumps(_records(summaries, bound.length_m), indent=1), encoding="utf-8")
    return Table2Report(markdown, bound.length_m, summaries, [table, records, *files])


def _records(summaries: Sequence[VariantSummary], bound_m: float) -> dict[str, Any]:
    """Every run's figures (the history is left out), for re-analysis."""
    return {
        "bound_m": bound_m,
        "variants": [
            {
                "name": s.variant.name,
                "group": s.variant.group,
                "runs": [
                    {
                        "seed": r.seed,
                        "runtime_s": r.runtime_s,
                        "fitness": r.fitness,
                        "feasible": r.feasible,
                        "iterations_to_1pct": r.iterations_to_1pct,
                        "length_m": r.length_m,
                    }
                    for r in s.runs
                ],
            }
            for s in summaries
        ],
    }


def _document(
    bench: BenchScenario,
    summaries: Sequence[VariantSummary],
    bound_m: float,
    runs: int,
    budget: tuple[int, int, int],
    seed0: int,
) -> str:
    particles, iterations, nodes = budget
    problem = bench.problem
    straight_m = math.dist(problem.start_m[:2], problem.goal_m[:2])
    lines = [
        f"### Table 2 on `{bench.scenario.name}` ({bench.source})",
        "",
        f"N = {particles} particles, T = {iterations} iterations, D = {nodes} nodes, "
        f"{runs} runs per variant (seeds {seed0}..{seed0 + runs - 1}); "
        f"{problem.terrain.rows} x {problem.terrain.cols} DEM cells, {problem.n_threats} threats; "
        f"visibility bound {bound_m:.1f} m (straight line {straight_m:.1f} m); "
        f"Python {platform.python_version()}.",
        "",
    ]
    for group, title in (
        ("paper", "Paper-faithful variants"),
        ("ablation", "Ablation (paper-faithful IPSO minus one improvement)"),
        ("product", "The product's ipso: default (coarse-search seeding) and seeding off"),
    ):
        rows = [s for s in summaries if s.variant.group == group]
        if rows:
            lines += [f"**{title}**", "", markdown_table(rows), ""]
    return "\n".join(lines).rstrip()
