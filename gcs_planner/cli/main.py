"""Entry point of the `gcs-planner` command: builds the parser from the command modules."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence
from typing import Protocol, TypeAlias, cast

from gcs_planner import __version__
from gcs_planner.cli.errors import EXIT_BAD_INPUT, BadInputError

# Each module registers one or more subcommands through `register(subparsers)`.
COMMAND_MODULES = (
    "gcs_planner.cli.plan",
    "gcs_planner.cli.convert",
    "gcs_planner.cli.vehicle",
    "gcs_planner.cli.serve",
    "gcs_planner.cli.demo",
    "gcs_planner.cli.bench",
    "gcs_planner.cli.schema",
)

Handler = Callable[[argparse.Namespace], int]
Subparsers: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"


class _CommandModule(Protocol):
    def register(self, subparsers: Subparsers) -> None: ...


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose usage errors exit with the project's bad-input code (2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="gcs-planner",
        description="Plan safe UAV paths with IPSO and fly them as MAVLink missions.",
    )
    parser.add_argument("--version", action="version", version=f"gcs-planner {__version__}")
    subparsers = cast(
        "Subparsers",
        parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_Parser),
    )
    for name in COMMAND_MODULES:
        module = cast(_CommandModule, importlib.import_module(name))
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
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
    except KeyboardInterrupt:
        print("gcs-planner: interrupted", file=sys.stderr)
        return 130
