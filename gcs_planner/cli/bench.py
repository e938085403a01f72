"""`gcs-planner bench table2`: the paper's Table 2 experiment, its ablation and figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs_planner.cli.arguments import Subparsers, add_command
from gcs_planner.cli.errors import EXIT_OK, BadInputError


def register(subparsers: Subparsers) -> None:
    bench = add_command(
        subparsers,
        "bench",
        "benchmarks: the paper's Table 2 and figures",
        "Benchmarks that reproduce the paper's experiments (see bench/ for the others).",
    )
    commands: Subparsers = bench.add_subparsers(title="benchmarks", metavar="BENCHMARK")
    table2 = add_command(
        commands,
        "table2",
        "4 algorithms x seeded runs (N=500, T=200, D=20), ablation, figures",
        "Reproduce the paper's Table 2 (paper-faithful pso, ldwpso, cpso, ipso), the IPSO "
        "ablation and the\nproduct's default ipso; write table2.md and the figures to --out.",
    )
    table2.add_argument("--runs", type=int, default=50, help="seeded runs per variant")
    table2.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="scenario JSON (default: the built-in one over the bundled Jacksboro DEM)",
    )
    table2.add_argument("--out", type=Path, default=Path("bench-output"), help="output folder")
    table2.add_argument("--particles", type=int, default=500, help="swarm size N")
    table2.add_argument("--iterations", type=int, default=200, help="iterations T")
    table2.add_argument("--nodes", type=int, default=20, help="free path nodes D")
    table2.add_argument("--seed0", type=int, default=0, help="seed of the first run")
    table2.add_argument("--no-ablation", action="store_true", help="skip the ablation rows")
    table2.add_argument("--no-product", action="store_true", help="skip the product's ipso rows")
    table2.add_argument("--quiet", action="store_true", help="no progress on stderr")
    table2.set_defaults(handler=run)
    bench.set_defaults(handler=lambda _args: _usage(bench))


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    raise BadInputError("bench: name a benchmark, e.g. `gcs-planner bench table2`")


def _progress(name: str, done: int, total: int) -> None:
    if sys.stderr.isatty():
        end = "\n" if done == total else ""
        print(f"\r  {name}: run {done}/{total}", end=end, file=sys.stderr, flush=True)
    elif done == total:
        print(f"  {name}: {total} runs done", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from gcs_planner.benchmarks.experiment import run_table2
    from gcs_planner.benchmarks.scenarios import load_bench_scenario
    from gcs_planner.planning.errors import ScenarioError

    for name in ("runs", "particles", "iterations", "nodes"):
        if getattr(args, name) < 1:
            raise BadInputError(f"--{name}: must be at least 1, got {getattr(args, name)}")
    if args.seed0 < 0:
        raise BadInputError(f"--seed0: must be >= 0, got {args.seed0}")
    if args.scenario is not None and not args.scenario.is_file():
        raise BadInputError(f"--scenario: no such file: {args.scenario}")
    try:
        bench = load_bench_scenario(args.scenario)
    except ScenarioError as exc:
        source = args.scenario if args.scenario is not None else "builtin scenario"
        raise BadInputError(f"{source}: {exc}") from None
    if args.out.exists() and not args.out.is_dir():
        raise BadInputError(f"--out: {args.out} exists and is not a folder")
    report = run_table2(
        bench,
        args.out,
        runs=args.runs,
        budget=(args.particles, args.iterations, args.nodes),
        seed0=args.seed0,
        ablation=not args.no_ablation,
        product=not args.no_product,
        progress=None if args.quiet else _progress,
    )
    print(report.markdown)
    print()
    for path in report.files:
        print(f"wrote {path}")
    return EXIT_OK
