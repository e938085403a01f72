"""Quality against the physical limit: 3-D path length / visibility bound, and feasibility.

    .venv/bin/python bench/quality.py [--seeds 5] [--paper-seeds 3] [--quick]

For each scenario (the Christmas Island DEM of bench/scenarios/christmas.json, the built-in
Jacksboro default of `gcs-planner bench table2` (the product's demo scenario), a long 35 km
crossing of the same DEM (bench/scenarios/jacksboro-long.json: ridges with more relief between
nodes than the AGL band is wide), and a synthetic Gaussian-peaks terrain) the bound
is the exact shortest horizontal start-goal path outside every collision disc
(`gcs_planner.planning.seeding.problem_bound`): no feasible path is shorter. Each run's ratio is
the 3-D length of the flown (smoothed, verified) path over that bound. Runs: the product's
default ipso with 20 and 10 nodes, the product's ipso with its seeding off, and the
paper-faithful pso, ldwpso, cpso and ipso (20 nodes), all at N = 500, T = 200, and, as a diagnostic,
the product's ipso with the optimiser's conservative terrain envelope replaced by the exact
clearance check. Target for the product's default: every run feasible, median ratio <= 1.03.
Prints markdown tables.
"""

from __future__ import annotations

import argparse
import functools
import math
import statistics
from pathlib import Path
from typing import Any
from unittest import mock

from gcs_planner.benchmarks.scenarios import BenchScenario, load_bench_scenario
from gcs_planner.planning import planner as planner_module
from gcs_planner.planning.cost import PathCost
from gcs_planner.planning.planner import PlanOptions, PlanResult, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.planning.seeding import problem_bound
from gcs_planner.terrain_io import load_terrain

HERE = Path(__file__).resolve().parent
SYNTHETIC: dict[str, Any] = {
    "version": 1,
    "name": "synthetic-peaks",
    "origin": {"lat_deg": 0.0, "lon_deg": 0.0},
    "terrain": {"synthetic": {"rows": 200, "cols": 200, "cell_size_m": 25.0, "seed": 4}},
    "start": {"x_m": 300.0, "y_m": 300.0, "agl_m": 150.0},
    "goal": {"x_m": 4600.0, "y_m": 4500.0, "agl_m": 150.0},
    "threats": [
        {"x_m": x, "y_m": y, "radius_m": r, "top_m": None}
        for x, y, r in (
            (1500.0, 1400.0, 400.0),
            (2500.0, 2600.0, 500.0),
            (3500.0, 3500.0, 350.0),
            (1200.0, 3000.0, 400.0),
            (3300.0, 1300.0, 400.0),
        )
    ],
    "uav": {"diameter_m": 5.0, "danger_margin_m": 50.0, "min_agl_m": 100.0, "max_agl_m": 400.0},
}


def scenarios() -> list[BenchScenario]:
    found = []
    christmas = HERE / "scenarios" / "christmas.json"
    try:
        found.append(load_bench_scenario(christmas))
    except Exception as exc:  # noqa: BLE001 - the shared DEM may be missing: report, go on
        print(f"(skipping {christmas.name}: {exc})")
    found.append(load_bench_scenario(None))
    found.append(load_bench_scenario(HERE / "scenarios" / "jacksboro-long.json"))
    scenario = parse_scenario(SYNTHETIC)
    terrain = load_terrain(scenario.terrain, None)
    problem = PlanningProblem.from_scenario(scenario, terrain)
    found.append(BenchScenario(scenario, terrain, problem, "synthetic"))
    return found


CONFIGS = (  # name, algorithm, paper_faithful, nodes, group, seeding (None: default)
    ("ipso (product default), 20 nodes", "ipso", False, 20, "product", None),
    ("ipso (product default), 10 nodes", "ipso", False, 10, "product", None),
    ("ipso (product, seeding off), 20 nodes", "ipso", False, 20, "paper", False),
    ("pso (paper-faithful)", "pso", True, 20, "paper", None),
    ("ldwpso (paper-faithful)", "ldwpso", True, 20, "paper", None),
    ("cpso (paper-faithful)", "cpso", True, 20, "paper", None),
    ("ipso (paper-faithful)", "ipso", True, 20, "paper", None),
    (
        "diagnostic: product ipso, exact clearance in the cost, 20 nodes",
        "ipso",
        False,
        20,
        "exact",
        None,
    ),
    (
        "diagnostic: product ipso, exact clearance in the cost, 10 nodes",
        "ipso",
        False,
        10,
        "exact",
        None,
    ),
)


def run(problem: PlanningProblem, options: PlanOptions, group: str) -> PlanResult:
    """plan(); the "exact" group swaps the optimiser's envelope clearance check for the exact
    bilinear one (a diagnostic of the envelope's false positives, not a product setting)."""
    if group != "exact":
        return plan(problem, options)
    exact = functools.partial(PathCost, clearance="exact")
    with mock.patch.object(planner_module, "PathCost", exact):
        return plan(problem, options)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="runs of the product configs")
    parser.add_argument("--paper-seeds", type=int, default=3, help="runs of the paper variants")
    parser.add_argument("--quick", action="store_true", help="tiny budgets (development)")
    args = parser.parse_args()
    particles, iterations = (60, 20) if args.quick else (500, 200)
    print(f"### Quality: 3-D length / visibility bound, N = {particles}, T = {iterations}\n")
    header = [
        "scenario",
        "planner",
        "feasible runs",
        "median ratio",
        "min .. max ratio",
        "median s",
    ]
    rows: list[list[str]] = []
    failures: list[str] = []
    for bench in scenarios():
        problem = bench.problem
        bound = problem_bound(problem).length_m
        straight = math.dist(problem.start_m[:2], problem.goal_m[:2])
        label = f"{bench.scenario.name} (bound {bound:.0f} m, straight {straight:.0f} m)"
        for name, algorithm, paper_faithful, nodes, group, seeding in CONFIGS:
            count = args.seeds if group != "paper" else args.paper_seeds
            if count < 1:
                continue
            ratios, feasible, walls = [], 0, []
            for seed in range(count):
                options = PlanOptions(
                    algorithm=algorithm,
                    particles=particles,
                    iterations=iterations,
                    nodes=nodes,
                    seed=seed,
                    paper_faithful=paper_faithful,
                    seeding=seeding,
                )
                result = run(problem, options, group)
                walls.append(result.runtime_s)
                feasible += result.feasible
                if result.feasible:
                    ratios.append(result.path_length_m / bound)
                elif group == "product":
                    reason = "; ".join(result.reasons[:2])
                    failures.append(f"- {bench.scenario.name}, {name}, seed {seed}: {reason}")
            median = f"{statistics.median(ratios):.4f}" if ratios else "n/a"
            spread = f"{min(ratios):.4f} .. {max(ratios):.4f}" if ratios else "n/a"
            rows.append(
                [
                    label,
                    name,
                    f"{feasible}/{count}",
                    median,
                    spread,
                    f"{statistics.median(walls):.3f}",
                ]
            )
            label = ""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    print("\n".join(lines))
    print("\nRatios over feasible runs only; infeasible runs have no valid length.")
    if failures:
        print("\nInfeasible runs of the product's default, with the verifier's reasons:\n")
        print("\n".join(failures))


if __name__ == "__main__":
    main()
