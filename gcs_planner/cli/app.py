"""The `gcs-planner` parser and the dispatch to a command's handler, with the exit codes.

The commands are listed in `COMMANDS` in workflow order. Each command module is light to
import (its `register` builds its options); its handler imports the heavy modules it needs
(numpy, the planner, pymavlink, FastAPI, matplotlib), so `--help` imports none of them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import cast

from gcs_planner import __version__
from gcs_planner.cli import (
    bench,
    convert,
    db,
    demo,
    mock,
    operate,
    plan,
    replan,
    schema,
    serve,
    vehicle,
    vehicles_process,
    worker,
)
from gcs_planner.cli.arguments import CliParser, Subparsers
from gcs_planner.cli.errors import EXIT_BAD_INPUT, EXIT_FAILURE, BadInputError

Handler = Callable[[argparse.Namespace], int]

COMMANDS: tuple[Callable[[Subparsers], None], ...] = (
    plan.register,
    convert.register,
    vehicle.register,  # upload, download, clear
    mock.register,
    operate.register,  # monitor, command
    replan.register,
    serve.register,
    worker.register,  # scale-out mode: a plan worker on Celery
    vehicles_process.register,  # scale-out mode: the vehicle links' one owner
    db.register,  # db upgrade, db current
    demo.register,
    bench.register,
    schema.register,
)


def build_parser() -> CliParser:
    parser = CliParser(
        prog="gcs-planner",
        description="Plan safe UAV paths with IPSO and fly them as MAVLink missions.\n"
        "Exit codes: 0 success, 1 the job failed, 2 bad input, 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"gcs-planner {__version__}")
    subparsers = cast(
        Subparsers,
        parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=CliParser),
    )
    for register in COMMANDS:
        register(subparsers)
    return parser


def run(argv: Sequence[str] | None = None) -> int:
    """Parse `argv` and run the command; the exit code (argparse exits itself on --help)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Handler | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return handler(args)
    except BadInputError as exc:
        print(f"gcs-planner: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print(
            "gcs-planner: out of memory: the job needs more memory than this machine has",
            file=sys.stderr,
        )
        return EXIT_FAILURE
