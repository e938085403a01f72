"""`run_table2`: the whole Table 2 experiment on one scenario, written to a folder.

Writes `table2.md` (the tables, the scenario, the budget) and the figures `figure2_convergence.png`,
`figure3_top_view.png`, `figure_ipso_3d.png` (paper-faithful IPSO) and, with the product row,
`figure_product_ipso_3d.png` into `out_dir`, and returns the markdown.
"""

from __future__ import annotations

import math
import platform
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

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
TABLE = "table2.md"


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
        convergence_figure(paper, out_dir / FIGURE2),
        top_view_figure(problem, paper, out_dir / FIGURE3, bound),
        view_3d_figure(problem, paper[-1], out_dir / FIGURE_3D),
    ]
    files += [
        view_3d_figure(problem, s, out_dir / FIGURE_PRODUCT_3D)
        for s in summaries
        if s.variant.group == "product"
    ]
    markdown = _document(bench, summaries, bound.length_m, runs, budget, seed0)
    table = out_dir / TABLE
    table.write_text(markdown + "\n", encoding="utf-8")
    return Table2Report(markdown, bound.length_m, summaries, [table, *files])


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
        ("product", "The product's default ipso (with coarse-search seeding)"),
    ):
        rows = [s for s in summaries if s.variant.group == group]
        if rows:
            lines += [f"**{title}**", "", markdown_table(rows), ""]
    return "\n".join(lines).rstrip()
