"""The parser pieces every command shares: the parser class, the help layout, value types.

Light on purpose: everything here is imported to build `--help`.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from typing import Any, NoReturn, TypeAlias

from gcs_planner.cli.errors import EXIT_BAD_INPUT

Subparsers: TypeAlias = "argparse._SubParsersAction[CliParser]"


class HelpFormatter(argparse.HelpFormatter):
    """Descriptions re-flowed to the terminal but with their paragraphs and `- ` list items
    kept, and every option's default shown."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        blocks = []
        for paragraph in textwrap.dedent(text).strip().split("\n\n"):
            items: list[list[str]] = []
            for line in paragraph.splitlines():
                words = line.strip()
                if not items or words.startswith("- "):
                    items.append([])
                items[-1].append(words)
            blocks.append(
                "\n".join(
                    textwrap.fill(
                        " ".join(item),
                        width,
                        initial_indent=indent,
                        subsequent_indent=indent + ("  " if item[0].startswith("- ") else ""),
                    )
                    for item in items
                )
            )
        return "\n\n".join(blocks)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default: Any = action.default
        hidden = default is None or default is False or default == argparse.SUPPRESS
        if hidden or default == [] or not action.option_strings or "%(default)" in text:
            return text
        return f"{text} (default: %(default)s)"


class CliParser(argparse.ArgumentParser):
    """A parser whose usage errors exit with the bad-input code (2), with the help layout."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def add_command(subparsers: Subparsers, name: str, summary: str, description: str) -> CliParser:
    """A subcommand with its one-line `summary` (in the command list) and `description`."""
    parser: CliParser = subparsers.add_parser(name, help=summary, description=description)
    return parser


def choice(text: str) -> str:
    """Choices are case-insensitive: `--algorithm IPSO` is `ipso`."""
    return text.strip().lower()


def positive_int(text: str) -> int:
    value = _int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def non_negative_int(text: str) -> int:
    value = _int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be >= 0")
    return value


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:  # also refuses NaN
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return value


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
