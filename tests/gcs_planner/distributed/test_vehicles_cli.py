"""`gcs-planner vehicles` refuses what it cannot run before it starts anything: no broker URL,
no vehicle, a connection string `serve` would refuse (exit 2, a message, no traceback); an
unreachable Redis or a vehicle another vehicles process runs (exit 1)."""

from __future__ import annotations

from pathlib import Path

import pytest
import redis

from gcs_planner.cli.app import run
from gcs_planner.distributed.names import Names
from tests.gcs_planner.api.support import free_tcp_port
from tests.services import redis_url

VEHICLE = "uav=udpout:127.0.0.1:14550"


@pytest.fixture(autouse=True)
def environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    for name in ("BROKER_URL", "VEHICLES", "VEHICLES_FILE", "DATABASE_URL", "REDIS_PREFIX"):
        monkeypatch.delenv(f"GCS_PLANNER_{name}", raising=False)
    monkeypatch.setenv("GCS_PLANNER_DATA_DIR", str(tmp_path))


@pytest.mark.parametrize(
    ("broker", "argv", "message"),
    [
        (None, ["--vehicle", VEHICLE], "GCS_PLANNER_BROKER_URL is not set"),
        (
            "http://127.0.0.1:6379",
            ["--vehicle", VEHICLE],
            "setting broker_url: Value error, must be",
        ),
        ("redis://127.0.0.1:6379/0", [], "no vehicles configured"),
        ("redis://127.0.0.1:6379/0", ["--vehicle", "uav=bogus:1"], "vehicle uav:"),
        ("redis://127.0.0.1:6379/0", ["--vehicle", "uav"], "expected NAME=URL[,profile]"),
    ],
)
def test_bad_settings_exit_2_with_a_message(
    broker: str | None,
    argv: list[str],
    message: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    if broker is not None:
        monkeypatch.setenv("GCS_PLANNER_BROKER_URL", broker)
    assert run(["vehicles", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_an_unreachable_redis_exits_1(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("GCS_PLANNER_BROKER_URL", f"redis://127.0.0.1:{free_tcp_port()}/0")
    assert run(["vehicles", "--vehicle", VEHICLE]) == 1
    assert "Redis unreachable" in capsys.readouterr().err


def test_a_vehicle_run_by_another_vehicles_process_exits_1(
    redis_prefix: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("GCS_PLANNER_BROKER_URL", redis_url())
    monkeypatch.setenv("GCS_PLANNER_REDIS_PREFIX", redis_prefix)
    client = redis.Redis.from_url(redis_url())
    try:
        client.set(Names(redis_prefix).vehicle_owner("uav"), "elsewhere/1/x", ex=60)
        assert run(["vehicles", "--vehicle", VEHICLE]) == 1
    finally:
        client.close()
    err = capsys.readouterr().err
    assert "'uav' by elsewhere/1/x" in err and "Traceback" not in err
