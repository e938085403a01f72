"""Speed of the planner at the paper's budget, against pyswarms, and how it scales.

    .venv/bin/python bench/speed.py [--runs 5] [--scaling-runs 2] [--quick]

Scenario: bench/scenarios/christmas.json (the real 5 m Christmas Island DEM from
../shared/testdata, 879 x 1045 cells, 6 threats). Prints markdown tables:
1. `plan()` wall time (median of --runs) for the product's ipso and the paper-faithful ipso at
   N = 500, T = 200, 20 nodes, with the share of the time spent outside cost evaluation (the cost
   time is `PlanResult.cost_eval_s`, the swarm's cost calls; seeding, smoothing and verification
   are outside).
2. The same cost function (`PathCost`, 20 nodes) minimised by pyswarms' GlobalBestPSO and by our
   swarm engine's plain `pso` at the same budget, and the time ratios.
3. Growth of the product ipso's time with N, T, nodes, threats and DEM size (the DEM resampled to
   several cell sizes over the same area; the time must not grow with the number of cells). The
   first plan on a new terrain also builds the cost's terrain envelope (cached on the terrain
   afterwards): it is shown in its own column, the medians are of the runs after it.
4. Time of the visibility bound and of the seeding with up to 100 random threats.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.ndimage import zoom

from gcs_planner.benchmarks.scenarios import load_bench_scenario
from gcs_planner.planning.cost import PathCost
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import Scenario, Threat
from gcs_planner.planning.seeding import coarse_seed_positions, problem_bound
from gcs_planner.planning.swarm import ALGORITHMS, SwarmSettings, run_swarm
from gcs_planner.planning.terrain import Terrain

SCENARIO = Path(__file__).resolve().parent / "scenarios" / "christmas.json"
EXTRA_THREATS_M = (
    (500.0, 3500.0, 200.0),
    (4800.0, 500.0, 200.0),
    (4800.0, 3800.0, 200.0),
    (600.0, 1800.0, 200.0),
    (2200.0, 4100.0, 200.0),
    (4500.0, 3000.0, 200.0),
)


def time_plan(problem: PlanningProblem, options: PlanOptions, runs: int) -> dict[str, float]:
    walls, shares, costs = [], [], []
    for run in range(runs):
        result = plan(problem, PlanOptions(**{**options.__dict__, "seed": options.seed + run}))
        walls.append(result.runtime_s)
        shares.append(1.0 - result.cost_eval_s / result.runtime_s)
        costs.append(result.cost.total if result.cost else float("nan"))
    return {
        "median_s": statistics.median(walls),
        "min_s": min(walls),
        "max_s": max(walls),
        "outside_share": statistics.median(shares),
        "median_cost": statistics.median(costs),
    }


def time_call(fn: Callable[[], float], runs: int) -> tuple[float, float]:
    """(median wall time, median returned value) of fn() over runs."""
    walls, values = [], []
    for _ in range(runs):
        started = time.perf_counter()
        values.append(fn())
        walls.append(time.perf_counter() - started)
    return statistics.median(walls), statistics.median(values)


def pyswarms_run(problem: PlanningProblem, budget: tuple[int, int, int], seed: int) -> float:
    from pyswarms.single import GlobalBestPSO

    particles, iterations, nodes = budget
    cost = PathCost(problem, nodes)
    np.random.seed(seed)  # pyswarms draws from numpy's global generator
    optimizer = GlobalBestPSO(
        n_particles=particles,
        dimensions=cost.n_dims,
        options={"c1": 1.5, "c2": 1.2, "w": 0.9},
        bounds=(cost.lower, cost.upper),
    )
    best_cost, _ = optimizer.optimize(cost, iters=iterations, verbose=False)
    return float(best_cost)


def engine_run(problem: PlanningProblem, budget: tuple[int, int, int], seed: int) -> float:
    particles, iterations, nodes = budget
    cost = PathCost(problem, nodes)
    settings = SwarmSettings(particles=particles, iterations=iterations)
    outcome = run_swarm(
        cost,
        cost.lower,
        cost.upper,
        ALGORITHMS["pso"](settings),
        settings,
        np.random.default_rng(seed),
    )
    return outcome.best_cost


def with_threats(scenario: Scenario, terrain: Terrain, count: int) -> PlanningProblem:
    base = list(scenario.threats)
    extra = [Threat(x_m=x, y_m=y, radius_m=r) for x, y, r in EXTRA_THREATS_M]
    threats = (base + extra)[:count]
    return PlanningProblem.from_scenario(scenario.model_copy(update={"threats": threats}), terrain)


def resampled(scenario: Scenario, terrain: Terrain, factor: float) -> PlanningProblem:
    grid = zoom(terrain.elevation_m, factor, order=1)
    rows, cols = grid.shape
    cell_x = terrain.width_m / (cols - 1)
    cell_y = terrain.height_m / (rows - 1)
    return PlanningProblem.from_scenario(scenario, Terrain(grid, cell_x, cell_y))


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--scaling-runs", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="tiny budgets (development)")
    args = parser.parse_args()
    bench = load_bench_scenario(SCENARIO)
    problem, scenario, terrain = bench.problem, bench.scenario, bench.terrain
    particles, iterations, nodes = (60, 20, 20) if args.quick else (500, 200, 20)
    budget = (particles, iterations, nodes)
    print(
        f"### Speed on `{scenario.name}`: {terrain.rows} x {terrain.cols} cells, "
        f"{problem.n_threats} threats, N = {particles}, T = {iterations}, {nodes} nodes\n"
    )

    rows = []
    product = PlanOptions(particles=particles, iterations=iterations, nodes=nodes)
    paper = PlanOptions(
        particles=particles, iterations=iterations, nodes=nodes, paper_faithful=True
    )
    figures = {}
    for name, options in (("ipso (product default)", product), ("ipso (paper-faithful)", paper)):
        f = time_plan(problem, options, args.runs)
        figures[name] = f
        rows.append(
            [
                name,
                f"{f['median_s']:.3f}",
                f"{f['min_s']:.3f} .. {f['max_s']:.3f}",
                f"{f['outside_share']:.1%}",
                f"{f['median_cost']:.1f}",
            ]
        )
    print(
        table(
            [
                "plan()",
                f"median wall s ({args.runs} runs)",
                "range s",
                "time outside cost",
                "median final cost",
            ],
            rows,
        )
    )
    print()

    ours_s = figures["ipso (product default)"]["median_s"]
    count = round(product.seed_fraction * particles)
    seed_s, _ = time_call(
        lambda: float(len(coarse_seed_positions(problem, nodes, count, np.random.default_rng(0)))),
        args.runs,
    )
    print(
        f"coarse-search seeding ({count} paths, inside the product ipso's plan()): "
        f"median {seed_s * 1000:.1f} ms = {seed_s / ours_s:.1%} of its wall time\n"
    )
    runs = max(1, min(args.runs, 3))
    py_s, py_cost = time_call(lambda: pyswarms_run(problem, budget, 0), runs)
    eng_s, eng_cost = time_call(lambda: engine_run(problem, budget, 0), runs)
    print(
        table(
            [
                "optimiser on the same PathCost",
                f"median wall s ({runs} runs)",
                "best cost",
                "time / product ipso plan()",
            ],
            [
                [
                    "pyswarms GlobalBestPSO (w 0.9, c1 1.5, c2 1.2)",
                    f"{py_s:.3f}",
                    f"{py_cost:.1f}",
                    f"{py_s / ours_s:.2f}x",
                ],
                [
                    "gcs-planner swarm engine, pso",
                    f"{eng_s:.3f}",
                    f"{eng_cost:.1f}",
                    f"{eng_s / ours_s:.2f}x",
                ],
                [
                    "gcs-planner plan(), ipso (product default)",
                    f"{ours_s:.3f}",
                    f"{figures['ipso (product default)']['median_cost']:.1f}",
                    "1.00x",
                ],
            ],
        )
    )
    print(f"\npyswarms / our pso engine: {py_s / eng_s:.2f}x\n")

    scale = 0.25 if args.quick else 1.0
    growth: list[list[str]] = []

    def measure(label: str, value: str, prob: PlanningProblem, **changes: int) -> None:
        options = PlanOptions(**{**product.__dict__, **changes})
        first = plan(prob, options).runtime_s  # a new terrain builds its envelope once
        f = time_plan(prob, options, args.scaling_runs)
        growth.append(
            [label, value, f"{f['median_s']:.3f}", f"{f['outside_share']:.1%}", f"{first:.3f}"]
        )

    for n in (125, 250, 500, 1000):
        measure("particles N", str(n), problem, particles=max(4, int(n * scale)))
    for t in (50, 100, 200, 400):
        measure("iterations T", str(t), problem, iterations=max(2, int(t * scale)))
    for d in (5, 10, 20, 40):
        measure("nodes", str(d), problem, nodes=d)
    for k in (0, 3, 6, 12):
        measure("threats", str(k), with_threats(scenario, terrain, k))
    for factor in (0.25, 0.5, 1.0, 2.0):
        prob = resampled(scenario, terrain, factor)
        cells = f"{prob.terrain.rows} x {prob.terrain.cols} ({prob.terrain.cell_x_m:.2f} m)"
        measure("DEM cells", cells, prob)
    print(
        table(
            [
                "varied",
                "value",
                f"median wall s ({args.scaling_runs} runs, after a first one)",
                "time outside cost",
                "first plan on the problem s",
            ],
            growth,
        )
    )
    print()
    print(visibility_table(scenario, terrain, args.runs))


def random_threats(scenario: Scenario, count: int, seed: int = 0) -> list[Threat]:
    """`count` random threats (60-150 m) over the Christmas grid, clear of the start and goal."""
    rng = np.random.default_rng(seed)
    threats: list[Threat] = []
    while len(threats) < count:
        x, y = rng.uniform(200.0, 5000.0), rng.uniform(200.0, 4200.0)
        r = rng.uniform(60.0, 150.0)
        ends = ((scenario.start.x_m, scenario.start.y_m), (scenario.goal.x_m, scenario.goal.y_m))
        if all(np.hypot(x - ex, y - ey) > r + 100.0 for ex, ey in ends):
            threats.append(Threat(x_m=x, y_m=y, radius_m=r))
    return threats


def visibility_table(scenario: Scenario, terrain: Terrain, runs: int) -> str:
    """Time of the exact visibility bound and of the coarse-search seeding (50 paths, 20 nodes)
    against the number of threats, up to the service's default limit of 100."""
    rows = []
    for count in (6, 25, 50, 100):
        update = {"threats": random_threats(scenario, count)}
        prob = PlanningProblem.from_scenario(scenario.model_copy(update=update), terrain)
        bound_s, _ = time_call(lambda p=prob: problem_bound(p).length_m, runs)
        seed_s, _ = time_call(
            lambda p=prob: float(coarse_seed_positions(p, 20, 50, np.random.default_rng(0)).size),
            runs,
        )
        rows.append([str(count), f"{bound_s * 1000:.1f}", f"{seed_s * 1000:.1f}"])
    return table(["random threats", "visibility bound ms", "seeding (50 paths) ms"], rows)


if __name__ == "__main__":
    main()
