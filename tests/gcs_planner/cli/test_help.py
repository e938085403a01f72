"""`--help` for people: every command described, every option explained with its default,
choices in any case, and a start-up that imports none of the heavy libraries."""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Iterator

import pytest

from gcs_planner.cli import choices
from gcs_planner.cli.app import build_parser

HEAVY = ("numpy", "scipy", "fastapi", "pydantic", "pymavlink", "matplotlib", "uvicorn")


def _commands(
    parser: argparse.ArgumentParser, prefix: str = ""
) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prefix}{name}", sub
                yield from _commands(sub, f"{prefix}{name} ")


COMMANDS = dict(_commands(build_parser()))


def _options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    skipped = (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)
    return [action for action in parser._actions if not isinstance(action, skipped)]


def test_every_command_is_there() -> None:
    assert {"plan", "convert", "upload", "download", "clear", "mock-autopilot", "serve"} <= set(
        COMMANDS
    )
    assert {"demo", "bench", "bench table2", "schema"} <= set(COMMANDS)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_has_a_description_and_every_option_a_help_line(name: str) -> None:
    parser = COMMANDS[name]
    assert parser.description and len(parser.description) > 20, name
    missing = [action.dest for action in _options(parser) if not action.help]
    assert missing == [], f"{name}: options without help: {missing}"


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_help_shows_every_default(name: str) -> None:
    parser = COMMANDS[name]
    text = " ".join(parser.format_help().split())
    for action in _options(parser):
        default = action.default
        if not action.option_strings or default is None or default is False or default == []:
            continue
        assert f"(default: {default})" in text, f"{name} {action.option_strings[0]}"


@pytest.mark.parametrize(
    ("command", "option"),
    [
        ("plan", "--algorithm"),
        ("plan", "--autopilot"),
        ("plan", "--end"),
        ("plan", "--alt-frame"),
        ("upload", "--target-system"),
        ("upload", "--target-component"),
        ("upload", "--mission-type"),
        ("mock-autopilot", "--profile"),
    ],
)
def test_the_options_the_issue_names_are_explained(command: str, option: str) -> None:
    [action] = [a for a in COMMANDS[command]._actions if option in a.option_strings]
    assert action.help and len(action.help) > 10


def test_choices_are_case_insensitive() -> None:
    args = build_parser().parse_args(
        ["plan", "s.json", "--algorithm", "IPSO", "--autopilot", "PX4", "--end", "Land"]
    )
    assert (args.algorithm, args.autopilot, args.end) == ("ipso", "px4", "land")
    args = build_parser().parse_args(["mock-autopilot", "--listen", "udp:h:1", "--profile", "PX4"])
    assert args.profile == "px4"


def test_an_unknown_choice_is_still_refused(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["plan", "s.json", "--algorithm", "GWO"])
    assert exc.value.code == 2
    assert "invalid choice: 'gwo'" in capsys.readouterr().err


def test_the_spelled_out_choices_match_their_registries() -> None:
    from gcs_planner.planning.swarm import ALGORITHMS
    from mission.frames import AltFrame
    from mission.items import MissionType
    from mission.mock import PROFILES as MOCK_PROFILES
    from mission.options import EndAction
    from mission.profiles import PROFILES

    assert set(choices.ALGORITHMS) == set(ALGORITHMS)
    assert set(choices.AUTOPILOTS) == set(PROFILES) == set(MOCK_PROFILES)
    assert set(choices.ALT_FRAMES) == {frame.value for frame in AltFrame}
    assert set(choices.END_ACTIONS) == {action.value for action in EndAction}
    assert set(choices.MISSION_TYPES) == {t.name.lower() for t in MissionType} - {"all"}


@pytest.mark.parametrize(
    "code",
    [
        "import gcs_planner.cli.main",
        "from gcs_planner.cli.main import main; main(['--help'])",
        "from gcs_planner.cli.main import main; main(['plan', '--help'])",
        "from gcs_planner.cli.main import main; main(['upload', '--help'])",
        "from gcs_planner.cli.main import main; main(['serve', '--help'])",
    ],
)
def test_start_up_imports_no_heavy_library(code: str) -> None:
    script = (
        "import sys\n"
        "try:\n"
        f"    {code}\n"
        "except SystemExit:\n"
        "    pass\n"
        "loaded = {m.split('.')[0] for m in sys.modules}\n"
        f"print(sorted(loaded & {set(HEAVY)!r}), file=sys.stderr)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stderr.strip().splitlines()[-1] == "[]"
