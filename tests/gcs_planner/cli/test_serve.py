"""`gcs-planner serve` options: defaults, overrides of the environment, bad input exits 2."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs_planner.cli.app import build_parser
from gcs_planner.cli.errors import BadInputError
from gcs_planner.cli.main import main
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


@pytest.mark.parametrize(
    ("vehicle", "message"),
    [
        (
            "a=udpout:127.0.0.1",
            "vehicle a: connection 'udpout:127.0.0.1': expected udpout:HOST:PORT",
        ),
        ("b=udpout:127.0.0.1:99999", "vehicle b: .* port must be 0..65535"),
        ("c=udpout:127.0.0.1:0", "vehicle c: .* port 0 only works"),
        ("d=bogus:host:5", "vehicle d: .* expected udpin:"),
    ],
)
def test_a_vehicle_url_that_cannot_be_opened_is_refused_at_start(
    vehicle: str, message: str
) -> None:
    with pytest.raises(BadInputError, match=message):
        settings_from_args(parse("--vehicle", vehicle))  # type: ignore[arg-type]


def test_vehicles_file_urls_are_checked_too(tmp_path: Path) -> None:
    path = tmp_path / "vehicles.json"
    path.write_text(json.dumps({"vehicles": [{"name": "far", "url": "udpout:10.0.0.9:70000"}]}))
    with pytest.raises(BadInputError, match=r"vehicle far: .*port must be 0\.\.65535"):
        settings_from_args(parse("--vehicles-file", str(path)))  # type: ignore[arg-type]


def test_mavproxy_style_udp_vehicle_is_accepted() -> None:
    settings = settings_from_args(parse("--vehicle", "gcs=udp:127.0.0.1:14550"))  # type: ignore[arg-type]
    assert [v.url for v in settings.all_vehicles()] == ["udp:127.0.0.1:14550"]


@pytest.fixture
def taken_port() -> Iterator[int]:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as other:
        other.bind(("127.0.0.1", 0))
        other.listen()
        yield int(other.getsockname()[1])


def test_a_taken_port_exits_1_before_claiming_to_serve(taken_port: int, tmp_path: Path) -> None:
    argv = ["serve", "--port", str(taken_port), "--db", str(tmp_path / "db.sqlite")]
    done = subprocess.run(
        [sys.executable, "-m", "gcs_planner", *argv],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 1, done.stderr
    assert f"port {taken_port} on 127.0.0.1 is taken" in done.stderr
    assert "--port" in done.stderr and "Traceback" not in done.stderr
    assert "serving" not in done.stdout


def test_an_address_that_is_not_local_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["serve", "--host", "192.0.2.1", "--port", "8000", "--db", str(tmp_path / "d.sqlite")]
    assert main(argv) == 2  # TEST-NET-1: never an address of this machine
    assert "cannot bind" in capsys.readouterr().err
