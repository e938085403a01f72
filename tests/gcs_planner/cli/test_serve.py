"""`gcs-planner serve` options: defaults, overrides of the environment, bad input exits 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs_planner.cli.errors import BadInputError
from gcs_planner.cli.main import build_parser, main
from gcs_planner.cli.serve import settings_from_args


def parse(*argv: str) -> object:
    return build_parser().parse_args(["serve", *argv])


def test_defaults_bind_loopback_port_8000() -> None:
    args = parse()
    assert (args.host, args.port) == ("127.0.0.1", 8000)  # type: ignore[attr-defined]


def test_options_override_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("GCS_PLANNER_WORKERS", "4")
    monkeypatch.setenv("GCS_PLANNER_VEHICLES", '[{"name": "env", "url": "udpout:h:1"}]')
    args = parse(
        "--db",
        str(tmp_path / "x.db"),
        "--workers",
        "2",
        "--vehicle",
        "a=udpout:127.0.0.1:14550",
        "--vehicle",
        "b=tcp:10.0.0.1:5760,px4",
    )
    settings = settings_from_args(args)  # type: ignore[arg-type]
    assert settings.workers == 2 and settings.database_path == tmp_path / "x.db"
    assert [(v.name, v.profile) for v in settings.all_vehicles()] == [
        ("env", "ardupilot"),
        ("a", "ardupilot"),
        ("b", "px4"),
    ]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--workers", "0"], "setting workers"),
        (["--port", "70000"], "--port 70000"),
        (["--vehicle", "novalue"], "NAME=URL"),
        (["--vehicle", "a=x:1", "--vehicle", "a=y:2"], "duplicate names a"),
    ],
)
def test_bad_options_are_bad_input(argv: list[str], message: str) -> None:
    with pytest.raises(BadInputError, match=message):
        settings_from_args(parse(*argv))  # type: ignore[arg-type]


def test_bad_options_exit_2_with_a_message(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["serve", "--workers", "0"]) == 2
    assert "workers" in capsys.readouterr().err


def test_a_database_that_cannot_be_opened_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("x")
    assert main(["serve", "--db", str(not_a_folder / "db.sqlite")]) == 2
    assert "database" in capsys.readouterr().err
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(b"not a database at all" * 50)
    assert main(["serve", "--db", str(garbage)]) == 2
