"""Quality against the physical limit and the best known path; feasibility re-checked exactly.

    .venv/bin/python bench/quality.py [--seeds 5] [--paper-seeds 3] [--quick]
        [--only classic|suite] [--suite-seed 0] [--ompl-s 1.0]

Two parts, each printed as a markdown table.

Classic scenarios (the Christmas Island DEM of bench/scenarios/christmas.json, the built-in
Jacksboro default of `gcs-planner bench table2`, a long 35 km crossing of the same DEM in
bench/scenarios/jacksboro-long.json, a synthetic Gaussian-peaks terrain): each run's ratio is
the 3-D length of the flown (smoothed, verified) path over the visibility bound (the exact
shortest horizontal path inside the map and outside every collision disc,
`gcs_planner.planning.seeding.problem_bound`; no feasible path is shorter). Runs: the product's
default ipso with 20 and 10 nodes, with its seeding off, the paper-faithful pso, ldwpso, cpso
and ipso, and, as a diagnostic, the product's ipso with the optimiser's terrain envelope
replaced by the exact clearance check (`PlanOptions(clearance="exact")`). Targets: every run of
the product feasible, median ratio <= 1.03; product run time no worse than before.

Terrain suite (`gcs_planner.benchmarks.terrain_suite`: canyons, a plateau, spike and pit
lattices, ridges with crests on cell columns, a threat wall with a gap near the map edge and
closed, rolling ridges, tiny grids): each run's horizontal path length against the bound and
against the best known path (the shortest feasible horizontal path of any run of any method
here, or the scenario's own reference path). Runs: the product's default ipso, the
paper-faithful variants and, when the `ompl` package is installed, OMPL's BIT* (a
sampling-based peer: states (x, y, h AGL) in the band, every motion a straight leg that must
pass the exact check, `--ompl-s` seconds per run, then OMPL's path simplifier). Targets: where a
path exists, 5/5 product runs feasible with median <= 1.05 x best known, in <= 1.5 s each.

Everywhere: a run counts as feasible only when its path also passes an independent re-check
(every leg of the dense path through `route_legs.legs_violation_m`, exact for the bilinear
terrain); a planner that claims feasible and fails it is listed as a false "feasible".
All runs use N = 500, T = 200 (the CLI's default budget) unless --quick.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.benchmarks.scenarios import BenchScenario, load_bench_scenario
from gcs_planner.benchmarks.terrain_suite import SuiteScenario, terrain_suite
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.route_legs import legs_violation_m, segments_violation_m
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.planning.seeding import problem_bound
from gcs_planner.terrain_io import load_terrain

FloatArray = NDArray[np.float64]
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
# name, algorithm, paper_faithful, nodes, group, extra PlanOptions fields
Config = tuple[str, str, bool, int, str, dict[str, Any]]
CLASSIC: tuple[Config, ...] = (
    ("ipso (product default), 20 nodes", "ipso", False, 20, "product", {}),
    ("ipso (product default), 10 nodes", "ipso", False, 10, "product", {}),
    ("ipso (product, seeding off), 20 nodes", "ipso", False, 20, "paper", {"seeding": False}),
    ("pso (paper-faithful)", "pso", True, 20, "paper", {}),
    ("ldwpso (paper-faithful)", "ldwpso", True, 20, "paper", {}),
    ("cpso (paper-faithful)", "cpso", True, 20, "paper", {}),
    ("ipso (paper-faithful)", "ipso", True, 20, "paper", {}),
    ("diagnostic: product ipso, exact clearance, 20 nodes", "ipso", False, 20, "product",
     {"clearance": "exact"}),
    ("diagnostic: product ipso, exact clearance, 10 nodes", "ipso", False, 10, "product",
     {"clearance": "exact"}),
)  # fmt: skip
SUITE = CLASSIC[:1] + CLASSIC[3:7]


@dataclass
class Runs:
    """The outcome of one planner's runs on one scenario."""

    lengths_m: list[float] = field(default_factory=list)  # feasible, re-checked runs only
    walls_s: list[float] = field(default_factory=list)
    count: int = 0
    false_feasible: int = 0
    reasons: list[str] = field(default_factory=list)  # of the infeasible runs


def classic_scenarios() -> list[BenchScenario]:
    found = []
    christmas = HERE / "scenarios" / "christmas.json"
    try:
        found.append(load_bench_scenario(christmas))
    except Exception as exc:  # noqa: BLE001 - the shared DEM may be missing: report, go on
        print(f"(skipping {christmas.name}: {exc})")
    found.append(load_bench_scenario(None))
    found.append(load_bench_scenario(HERE / "scenarios" / "jacksboro-long.json"))
    found.append(_bench(SYNTHETIC, "synthetic"))
    return found


def _bench(data: dict[str, Any], source: str) -> BenchScenario:
    scenario = parse_scenario(data)
    terrain = load_terrain(scenario.terrain, None)
    problem = PlanningProblem.from_scenario(scenario, terrain)
    return BenchScenario(scenario, terrain, problem, source)


def horizontal_m(path: FloatArray) -> float:
    return float(np.hypot(*np.diff(path[:, :2], axis=0).T).sum())


RECHECK_TOLERANCE_M = 1e-3  # the verifier's own: float32 optimiser coordinates round at ~1 mm


def passes_recheck(problem: PlanningProblem, path: FloatArray) -> bool:
    """Every leg of the (M, 3) path within the band (exact), out of the collision zones, within
    the climb limits and the map, to `RECHECK_TOLERANCE_M`."""
    if path.shape[0] < 2:
        return False
    return bool(legs_violation_m(problem, path).max() <= RECHECK_TOLERANCE_M)


def run_planner(
    problem: PlanningProblem, options: PlanOptions, runs: Runs, three_d: bool = False
) -> None:
    result = plan(problem, options)
    runs.count += 1
    runs.walls_s.append(result.runtime_s)
    if not result.feasible:
        runs.reasons.append(f"seed {options.seed}: " + "; ".join(result.reasons[:2]))
        return
    if not passes_recheck(problem, result.path_local):
        runs.false_feasible += 1
        return
    path = result.path_local
    length = result.path_length_m if three_d else horizontal_m(path)
    runs.lengths_m.append(length)


def ompl_path(problem: PlanningProblem, seed: int, budget_s: float) -> FloatArray | None:
    """OMPL BIT* over states (x, y, h_agl); a motion is valid when the straight AMSL leg between
    the two states passes the exact check. The simplified path, or None without a solution."""
    from ompl import base as ob  # type: ignore[import-untyped]
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    terrain = problem.terrain
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for axis, (low, high) in enumerate(
        ((0.0, terrain.width_m), (0.0, terrain.height_m), (problem.min_agl_m, problem.max_agl_m))
    ):
        bounds.setLow(axis, low)
        bounds.setHigh(axis, high)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    info = setup.getSpaceInformation()

    def amsl(state: Any) -> FloatArray:
        x, y, h = state[0], state[1], state[2]
        return np.array([x, y, h + float(terrain.height_at(np.array(x), np.array(y)))])

    def leg_ok(a: FloatArray, b: FloatArray) -> bool:
        return bool(segments_violation_m(problem, a[None, :], b[None, :])[0] <= 0.0)

    class Motion(ob.MotionValidator):  # type: ignore[misc]
        def checkMotion(self, s1: Any, s2: Any, *_: Any) -> bool:  # noqa: N802 - OMPL's name
            return leg_ok(amsl(s1), amsl(s2))

    setup.setStateValidityChecker(lambda state: leg_ok(amsl(state), amsl(state)))
    validator = Motion(info)
    info.setMotionValidator(validator)
    ends = []
    for point in (problem.start_m, problem.goal_m):
        state = space.allocState()
        ground = float(terrain.height_at(np.array(point[0]), np.array(point[1])))
        state[0], state[1], state[2] = float(point[0]), float(point[1]), float(point[2] - ground)
        ends.append(state)
    setup.setStartAndGoalStates(ends[0], ends[1])
    setup.setPlanner(og.BITstar(info))
    if not setup.solve(budget_s) or not setup.haveExactSolutionPath():
        return None
    setup.simplifySolution(0.2 * budget_s)
    solution = setup.getSolutionPath()
    return np.array([amsl(solution.getState(i)) for i in range(solution.getStateCount())])


def run_ompl(problem: PlanningProblem, seed: int, budget_s: float, runs: Runs) -> None:
    started = time.perf_counter()
    path = ompl_path(problem, seed, budget_s)
    runs.count += 1
    runs.walls_s.append(time.perf_counter() - started)
    if path is not None:
        if passes_recheck(problem, path):
            runs.lengths_m.append(horizontal_m(path))
        else:
            runs.false_feasible += 1


def ompl_installed() -> bool:
    return importlib.util.find_spec("ompl") is not None


def _options(args: argparse.Namespace, algorithm: str, faithful: bool, nodes: int, seed: int,
             extra: dict[str, Any]) -> PlanOptions:  # fmt: skip
    particles, iterations = (60, 20) if args.quick else (500, 200)
    return PlanOptions(
        algorithm=algorithm,
        particles=particles,
        iterations=iterations,
        nodes=nodes,
        seed=seed,
        paper_faithful=faithful,
        **extra,
    )


def _row(label: str, name: str, runs: Runs, reference_m: float, wall: bool = True) -> list[str]:
    ratios = sorted(length / reference_m for length in runs.lengths_m)
    median = f"{statistics.median(ratios):.4f}" if ratios else "n/a"
    worst = f"{ratios[-1]:.4f}" if ratios else "n/a"
    spread = f"{ratios[0]:.4f} .. {worst}" if ratios else "n/a"
    walls = f"{statistics.median(runs.walls_s):.3f}" if runs.walls_s else "n/a"
    return [label, name, f"{len(runs.lengths_m)}/{runs.count}", median, spread if wall else worst,
            walls]  # fmt: skip


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def classic(args: argparse.Namespace, false_claims: list[str]) -> None:
    particles, iterations = (60, 20) if args.quick else (500, 200)
    print(f"### Quality: 3-D length / visibility bound, N = {particles}, T = {iterations}\n")
    rows: list[list[str]] = []
    failures: list[str] = []
    for bench in classic_scenarios():
        problem = bench.problem
        bound = problem_bound(problem).length_m
        straight = math.dist(problem.start_m[:2], problem.goal_m[:2])
        label = f"{bench.scenario.name} (bound {bound:.0f} m, straight {straight:.0f} m)"
        for name, algorithm, faithful, nodes, group, extra in CLASSIC:
            count = args.seeds if group == "product" else args.paper_seeds
            runs = Runs()
            for seed in range(count):
                options = _options(args, algorithm, faithful, nodes, seed, extra)
                run_planner(problem, options, runs, three_d=True)
            if runs.false_feasible:
                false_claims.append(f"- {bench.scenario.name}, {name}: {runs.false_feasible}")
            if group == "product" and not extra:
                failures += [f"- {bench.scenario.name}, {name}, {r}" for r in runs.reasons]
            rows.append(_row(label, name, runs, bound))
            label = ""
    header = ["scenario", "planner", "feasible runs", "median ratio", "min .. max ratio",
              "median s"]  # fmt: skip
    print(_table(header, rows))
    if failures:
        print("\nInfeasible runs of the product's default, with the verifier's reasons:\n")
        print("\n".join(failures))


def suite(args: argparse.Namespace, false_claims: list[str]) -> None:
    particles, iterations = (60, 20) if args.quick else (500, 200)
    with_ompl = ompl_installed()
    print(f"\n### Terrain suite: horizontal length / best known, N = {particles}, T = {iterations}")
    print(f"(suite seed {args.suite_seed}; OMPL BIT*: " + (
        f"{args.ompl_s:g} s per run)" if with_ompl else "not installed)") + "\n")  # fmt: skip
    rows: list[list[str]] = []
    for item in terrain_suite(args.suite_seed):
        problem = _bench(item.data, "suite").problem
        results: dict[str, Runs] = {}
        for name, algorithm, faithful, nodes, group, extra in SUITE:
            count = args.seeds if group == "product" else args.paper_seeds
            results[name] = runs = Runs()
            for seed in range(count):
                run_planner(problem, _options(args, algorithm, faithful, nodes, seed, extra), runs)
        if with_ompl:
            results["OMPL BIT* (peer)"] = runs = Runs()
            for seed in range(args.seeds):
                run_ompl(problem, seed, args.ompl_s, runs)
        rows += _suite_rows(item, problem, results, false_claims)
    header = ["scenario", "planner", "feasible runs", "median / best known", "worst / best known",
              "median s"]  # fmt: skip
    print(_table(header, rows))
    print("\nRatios over feasible (re-checked) runs; best known = the shortest feasible path of "
          "any run here or the scenario's reference path.")  # fmt: skip


def _suite_rows(
    item: SuiteScenario, problem: PlanningProblem, results: dict[str, Runs], claims: list[str]
) -> list[list[str]]:
    bound = problem_bound(problem).length_m
    known = [length for runs in results.values() for length in runs.lengths_m]
    if item.reference_m is not None:
        known.append(horizontal_m(item.reference_m))
    best = min(known) if known else math.inf
    label = f"{item.name} (bound {bound:.0f} m, best known {best:.0f} m)"
    if not known:
        label = f"{item.name} (bound {bound:g} m, no path exists)"
    rows = []
    for name, runs in results.items():
        if runs.false_feasible:
            claims.append(f"- {item.name}, {name}: {runs.false_feasible}")
        rows.append(_row(label, name, runs, best, wall=False))
        label = ""
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="runs of the product (and OMPL)")
    parser.add_argument("--paper-seeds", type=int, default=3, help="runs of the paper variants")
    parser.add_argument("--quick", action="store_true", help="tiny budgets (development)")
    parser.add_argument("--only", choices=("classic", "suite"), help="run one part only")
    parser.add_argument("--suite-seed", type=int, default=0, help="the terrain suite's draw")
    parser.add_argument("--ompl-s", type=float, default=1.0, help="OMPL time per run (s)")
    args = parser.parse_args()
    false_claims: list[str] = []
    if args.only != "suite":
        classic(args, false_claims)
    if args.only != "classic":
        suite(args, false_claims)
    print("\nFalse \"feasible\" (claimed feasible, failed the exact re-check): " + (
        "none" if not false_claims else "\n" + "\n".join(false_claims)))  # fmt: skip


if __name__ == "__main__":
    main()
