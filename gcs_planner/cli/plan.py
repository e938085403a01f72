"""`gcs-planner plan SCENARIO.json`: plan one path and print a one-screen summary.

Everything that can be checked before planning is: the options, the output paths and their
extensions, the scenario, and whether the budget fits in memory. The planner and the writers
are imported in `run` only, so that `--help` stays fast.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from gcs_planner.cli import export_options
from gcs_planner.cli.arguments import Subparsers, add_command, choice, positive_float
from gcs_planner.cli.choices import ALGORITHMS
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError
from gcs_planner.cli.memory import DEFAULT_MAX_MEMORY_GB, available_memory_bytes, check_memory
from gcs_planner.cli.outputs import OutputSpec, check_outputs
from gcs_planner.cli.progress import ProgressBar
from gcs_planner.planning import defaults

if TYPE_CHECKING:
    from gcs_planner.planning.planner import PlanOptions, PlanResult
    from gcs_planner.planning.problem import PlanningProblem
    from gcs_planner.planning.scenario import Scenario
    from gcs_planner.planning.terrain import Terrain

REPORT = OutputSpec("--report", (".json",))
PLOT = OutputSpec("--plot", (".png",))

__all__ = ["ProgressBar", "fence_summary", "register", "run", "summary"]


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not defaults.MIN_SEED <= value <= defaults.MAX_SEED:
        raise argparse.ArgumentTypeError(
            f"{value} must be in [{defaults.MIN_SEED}, {defaults.MAX_SEED}]"
        )
    return value


MAX_CELLS_ENV = "GCS_PLANNER_MAX_GRID_CELLS"


def _max_cells(args: argparse.Namespace) -> int:
    """--max-cells, else $GCS_PLANNER_MAX_GRID_CELLS (as the service reads it), else the core's
    default."""
    if args.max_cells is not None:
        return int(args.max_cells)
    text = os.environ.get(MAX_CELLS_ENV)
    if text is None or not text.strip():
        return defaults.MAX_GRID_CELLS
    try:
        return _positive_int(text.strip())
    except argparse.ArgumentTypeError as exc:
        raise BadInputError(f"{MAX_CELLS_ENV}: {exc}") from None


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "plan",
        "plan a safe path for a scenario file",
        "Plan a path over the scenario's terrain around its threats (PSO, LDWPSO, CPSO or "
        "IPSO), smooth it, verify it,\nand optionally write the report, a plot and the mission "
        "files. Exit 0 feasible, 1 infeasible, 2 bad input.",
    )
    parser.add_argument("scenario", type=Path, metavar="SCENARIO.json", help="scenario file")
    parser.add_argument(
        "--algorithm",
        type=choice,
        choices=ALGORITHMS,
        default="ipso",
        help="optimiser: the paper's PSO baselines or the product's IPSO (any case)",
    )
    parser.add_argument(
        "--particles", type=_positive_int, default=defaults.PARTICLES, help="swarm size N"
    )
    parser.add_argument(
        "--iterations", type=_positive_int, default=defaults.ITERATIONS, help="iterations T"
    )
    parser.add_argument(
        "--nodes", type=_positive_int, default=defaults.NODES, help="free path nodes D"
    )
    parser.add_argument("--seed", type=_seed, default=defaults.SEED, help="random seed")
    parser.add_argument(
        "--max-cells",
        type=_positive_int,
        default=None,
        help=f"largest terrain grid in cells (default: ${MAX_CELLS_ENV} or "
        f"{defaults.MAX_GRID_CELLS})",
    )
    parser.add_argument(
        "--max-memory-gb",
        type=positive_float,
        default=DEFAULT_MAX_MEMORY_GB,
        help="refuse a budget whose estimated memory is above this (and above 80%% of what "
        "the machine has available)",
    )
    parser.add_argument("--report", type=Path, metavar="OUT.json", help="write the report JSON")
    parser.add_argument("--plot", type=Path, metavar="OUT.png", help="write the top/3-D plot")
    export_options.add_export_arguments(parser)
    parser.set_defaults(handler=run)


def summary(scenario: Scenario, result: PlanResult) -> str:
    """The one-screen text summary of a plan."""
    lines = [
        f"scenario   {scenario.name}",
        f"algorithm  {result.algorithm} (N={result.particles}, T={result.iterations}, "
        f"nodes={result.attempts[0].nodes if result.attempts else result.nodes}, "
        f"seed={result.seed}{', seeded' if result.seeded else ''})",
        f"status     {result.status}",
        f"runtime    {result.runtime_s:.3f} s",
    ]
    if result.cost is not None:
        cost = result.cost
        lines.append(
            f"cost       total {cost.total:,.1f} = length {cost.length:,.1f} + threat "
            f"{cost.threat:,.1f} + altitude {cost.altitude:,.1f} + smoothness "
            f"{cost.smoothness:,.2f} (violation {cost.violation:,.2f} m flown, "
            f"{cost.optimiser_violation:,.2f} m seen by the optimiser)"
        )
    lines.extend(_retry_lines(result))
    lines.append(f"path       {result.path_local.shape[0]} points, {result.path_length_m:,.1f} m")
    lines.append(f"AGL        {result.min_agl_m:.1f} .. {result.max_agl_m:.1f} m")
    clearance_m = result.min_threat_clearance_m
    if math.isinf(clearance_m):
        lines.append("clearance  no threat in the way")
    else:
        lines.append(f"clearance  {clearance_m:.1f} m from the nearest collision zone")
    lines.extend(f"reason     {reason}" for reason in result.reasons)
    return "\n".join(lines)


def _retry_lines(result: PlanResult) -> list[str]:
    """What each optimiser run gave when the planner retried with more nodes, and which run
    the plan is."""
    if not result.retried:
        return []
    lines = []
    for attempt in result.attempts:
        verdict = "feasible" if attempt.feasible else "infeasible"
        kept = " (kept)" if attempt.nodes == result.nodes else ""
        lines.append(f"attempt    {attempt.nodes} nodes: cost {attempt.cost:,.1f}, {verdict}{kept}")
        if attempt.retry_reason:
            lines.append(f"retry      {attempt.retry_reason}: planned again with more nodes")
    return lines


def fence_summary(scenario: Scenario, terrain: Terrain, result: PlanResult) -> list[str]:
    """The fence lines of a feasible plan's summary: what it holds, what it leaves out."""
    from gcs_planner.plan_fence import plan_fence

    planned = plan_fence(scenario, terrain, result)
    fence = planned.fence
    verdict = "path inside" if planned.check.inside else "PATH OUTSIDE"
    lines = [
        f"fence      1 inclusion polygon ({fence.polygon_source}), {len(fence.circles)} "
        f"exclusion circles, threats left out: {len(fence.left_out)}; {verdict}"
    ]
    lines += [f"left out   threats[{out.threat}]: {out.reason}" for out in fence.left_out]
    lines += [f"fence      {reason}" for reason in planned.check.reasons]
    if scenario.rally:
        lines.append(f"rally      {len(scenario.rally)} points")
    return lines


def _write_report(path: Path, scenario: Scenario, terrain: Terrain, result: PlanResult) -> None:
    from gcs_planner.report import build_report

    try:
        report = build_report(result, scenario, terrain)
        path.write_text(json.dumps(report, indent=1) + "\n", "utf-8")
    except OSError as exc:
        raise BadInputError(f"--report: cannot write {path}: {exc.strerror or exc}") from None


def _write_plot(path: Path, problem: PlanningProblem, result: PlanResult) -> None:
    from gcs_planner.plotting import plot_plan

    try:
        plot_plan(problem, {result.algorithm: result}, path)
    except OSError as exc:
        raise BadInputError(f"--plot: cannot write {path}: {exc.strerror or exc}") from None


def _check_budget(problem: PlanningProblem, options: PlanOptions, max_memory_gb: float) -> None:
    """Refuse, with the estimate, a budget that would not fit in memory."""
    from gcs_planner.planning.budget import plan_memory
    from gcs_planner.planning.swarm import SwarmSettings

    refined = min(2 * options.nodes, options.max_refined_nodes)
    estimate = plan_memory(
        options.particles,
        options.nodes,
        problem.n_threats,
        problem.terrain.rows * problem.terrain.cols,
        refined_nodes=refined if options.uses_refinement() else None,
        mutants=SwarmSettings().cauchy_mutants if options.algorithm == "ipso" else 0,
    )
    budget = f"--particles {options.particles} with {estimate.nodes} nodes"
    check_memory(estimate.bytes, budget, max_memory_gb, available_memory_bytes())


def run(args: argparse.Namespace) -> int:
    from gcs_planner.planning.errors import ScenarioError
    from gcs_planner.planning.planner import PlanOptions, plan
    from gcs_planner.planning.problem import PlanningProblem, ScenarioLimits
    from gcs_planner.terrain_io import load_scenario_file

    outputs = {REPORT: args.report, PLOT: args.plot, **export_options.export_outputs(args)}
    check_outputs(outputs, inputs=[("the scenario", args.scenario)])
    export_options.mission_options_from_args(args)  # refuse bad mission options before planning
    try:
        limits = ScenarioLimits(max_cells=_max_cells(args))
        scenario, terrain = load_scenario_file(args.scenario, limits)
        problem = PlanningProblem.from_scenario(scenario, terrain, limits)
    except ScenarioError as error:
        raise BadInputError(f"{args.scenario}: {error} ({error.status})") from None
    options = PlanOptions(
        algorithm=args.algorithm,
        particles=args.particles,
        iterations=args.iterations,
        nodes=args.nodes,
        seed=args.seed,
    )
    _check_budget(problem, options, args.max_memory_gb)
    result = plan(problem, options, progress=ProgressBar(sys.stderr))
    print(summary(scenario, result))
    if result.feasible:
        print("\n".join(fence_summary(scenario, terrain, result)))
    if args.report is not None:
        _write_report(args.report, scenario, terrain, result)
        print(f"report     {args.report}")
    if args.plot is not None:
        _write_plot(args.plot, problem, result)
        print(f"plot       {args.plot}")
    for written in export_options.write_exports(args, scenario, terrain, result):
        print(f"wrote      {written}")
    return EXIT_OK if result.feasible else EXIT_FAILURE
