"""`gcs-planner plan SCENARIO.json`: plan one path and print a one-screen summary."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TextIO

from gcs_planner import exports
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.planner import PlanOptions, PlanResult, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import Scenario
from gcs_planner.planning.swarm import ALGORITHMS
from gcs_planner.terrain_io import load_scenario_file

_BAR_WIDTH = 30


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
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be >= 0")
    return value


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "plan",
        help="plan a safe path for a scenario file",
        description="Plan a path (PSO, LDWPSO, CPSO or IPSO). "
        "Exit 0 feasible, 1 infeasible, 2 bad input.",
    )
    parser.add_argument("scenario", type=Path, metavar="SCENARIO.json", help="scenario file")
    parser.add_argument("--algorithm", choices=sorted(ALGORITHMS), default="ipso")
    parser.add_argument("--particles", type=_positive_int, default=500, help="swarm size N")
    parser.add_argument("--iterations", type=_positive_int, default=200, help="iterations T")
    parser.add_argument("--nodes", type=_positive_int, default=20, help="free path nodes D")
    parser.add_argument("--seed", type=_seed, default=1, help="random seed")
    parser.add_argument("--report", type=Path, metavar="OUT.json", help="write the report JSON")
    parser.add_argument("--plot", type=Path, metavar="OUT.png", help="write the top/3-D plot")
    exports.add_export_arguments(parser)
    parser.set_defaults(handler=run)


class ProgressBar:
    """A one-line progress bar on a terminal (stderr); silent when not a TTY."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.enabled = stream.isatty()

    def __call__(self, iteration: int, iterations: int, best_cost: float) -> None:
        if not self.enabled:
            return
        done = int(_BAR_WIDTH * iteration / iterations)
        bar = "#" * done + "." * (_BAR_WIDTH - done)
        self.stream.write(f"\r[{bar}] {iteration}/{iterations} best {best_cost:,.1f}")
        if iteration == iterations:
            self.stream.write("\n")
        self.stream.flush()


def summary(scenario: Scenario, result: PlanResult) -> str:
    """The one-screen text summary of a plan."""
    lines = [
        f"scenario   {scenario.name}",
        f"algorithm  {result.algorithm} (N={result.particles}, T={result.iterations}, "
        f"nodes={result.nodes}, seed={result.seed}{', seeded' if result.seeded else ''})",
        f"status     {result.status}",
        f"runtime    {result.runtime_s:.3f} s",
    ]
    if result.cost is not None:
        cost = result.cost
        lines.append(
            f"cost       total {cost.total:,.1f} = length {cost.length:,.1f} + threat "
            f"{cost.threat:,.1f} + altitude {cost.altitude:,.1f} + smoothness "
            f"{cost.smoothness:,.2f} (violation {cost.violation:,.2f} m)"
        )
    lines.append(f"path       {result.path_local.shape[0]} points, {result.path_length_m:,.1f} m")
    lines.append(f"AGL        {result.min_agl_m:.1f} .. {result.max_agl_m:.1f} m")
    clearance_m = result.min_threat_clearance_m
    if math.isinf(clearance_m):
        lines.append("clearance  no threat in the way")
    else:
        lines.append(f"clearance  {clearance_m:.1f} m from the nearest collision zone")
    lines.extend(f"reason     {reason}" for reason in result.reasons)
    return "\n".join(lines)


def _write_report(path: Path, scenario: Scenario, result: PlanResult) -> None:
    from gcs_planner.report import build_report

    try:
        path.write_text(json.dumps(build_report(result, scenario), indent=1) + "\n", "utf-8")
    except OSError as exc:
        raise BadInputError(f"--report: cannot write {path}: {exc.strerror or exc}") from None


def _write_plot(path: Path, problem: PlanningProblem, result: PlanResult) -> None:
    from gcs_planner.plotting import plot_plan

    try:
        plot_plan(problem, {result.algorithm: result}, path)
    except OSError as exc:
        raise BadInputError(f"--plot: cannot write {path}: {exc.strerror or exc}") from None


def run(args: argparse.Namespace) -> int:
    exports.mission_options_from_args(args)  # refuse bad mission options before planning
    try:
        scenario, terrain = load_scenario_file(args.scenario)
        problem = PlanningProblem.from_scenario(scenario, terrain)
    except ScenarioError as error:
        raise BadInputError(f"{args.scenario}: {error} ({error.status})") from None
    options = PlanOptions(
        algorithm=args.algorithm,
        particles=args.particles,
        iterations=args.iterations,
        nodes=args.nodes,
        seed=args.seed,
    )
    result = plan(problem, options, progress=ProgressBar(sys.stderr))
    print(summary(scenario, result))
    if args.report is not None:
        _write_report(args.report, scenario, result)
        print(f"report     {args.report}")
    if args.plot is not None:
        _write_plot(args.plot, problem, result)
        print(f"plot       {args.plot}")
    for written in exports.write_exports(args, scenario, terrain, result):
        print(f"wrote      {written}")
    return EXIT_OK if result.feasible else EXIT_FAILURE
