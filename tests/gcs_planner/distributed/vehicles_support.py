"""Helpers of the scale-out vehicle tests: a real `gcs-planner vehicles` subprocess, given the
settings an API replica uses, and a way to wait until it publishes a vehicle in Redis."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO

import redis

from gcs_planner.core.config import Settings
from gcs_planner.distributed.names import Names
from tests.services import redis_url

REPO = Path(__file__).resolve().parents[3]
START_S = 60.0
STOP_S = 30.0


def settings_env(settings: Settings) -> dict[str, str]:
    """The environment that gives a subprocess the same settings (vehicles via --vehicle)."""
    env = {key: value for key, value in os.environ.items() if not key.startswith("GCS_PLANNER_")}
    env.update({key: value for key, value in os.environ.items() if "_TEST_" in key})
    assert settings.broker_url is not None
    env.update(
        GCS_PLANNER_BROKER_URL=settings.broker_url,
        GCS_PLANNER_REDIS_PREFIX=settings.redis_prefix,
        GCS_PLANNER_DATABASE_URL=settings.database,
        GCS_PLANNER_COMMAND_TIMEOUT_S=str(settings.command_timeout_s),
        GCS_PLANNER_COMMAND_RETRIES=str(settings.command_retries),
        GCS_PLANNER_UPLOAD_TIMEOUT_S=str(settings.upload_timeout_s),
        GCS_PLANNER_SWEEP_INTERVAL_S=str(settings.sweep_interval_s),
    )
    return env


def write_vehicles_file(settings: Settings, path: Path) -> Path:
    """The settings' vehicles as a `--vehicles-file` (which, unlike `--vehicle`, carries every
    field: `time_scale`, target ids)."""
    vehicles = [vehicle.model_dump(mode="json") for vehicle in settings.all_vehicles()]
    path.write_text(json.dumps({"vehicles": vehicles}), encoding="utf-8")
    return path


class VehiclesCommand:
    """`gcs-planner vehicles` for `settings`, in a subprocess of its own (`start`, `stop`,
    `kill`); its output goes to `log_path`."""

    def __init__(self, settings: Settings, log_path: Path, extra_env: dict[str, str] | None = None):
        self.settings = settings
        self.names = Names(settings.redis_prefix)
        self.log_path = log_path
        self.env = {**settings_env(settings), **(extra_env or {})}
        self.process: subprocess.Popen[bytes] | None = None
        self._log: IO[bytes] | None = None

    def start(self) -> VehiclesCommand:
        """Start it and wait until it publishes every vehicle (its own state, not a dead one's)."""
        self._log = self.log_path.open("ab")
        vehicles = write_vehicles_file(self.settings, self.log_path.with_suffix(".json"))
        command = [
            sys.executable,
            "-m",
            "gcs_planner",
            "vehicles",
            "--vehicles-file",
            str(vehicles),
        ]
        self.process = subprocess.Popen(
            command, cwd=REPO, env=self.env, stdout=self._log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
        client = redis.Redis.from_url(redis_url())
        try:
            deadline = time.monotonic() + START_S
            for vehicle in self.settings.all_vehicles():
                key = self.names.vehicle_owner(vehicle.name)
                while not _owned_by(client.get(key), self.process.pid):
                    if self.process.poll() is not None or time.monotonic() > deadline:
                        raise AssertionError(f"gcs-planner vehicles did not start:\n{self.log()}")
                    time.sleep(0.05)
                while not client.exists(self.names.vehicle_state(vehicle.name)):
                    if time.monotonic() > deadline:
                        raise AssertionError(f"no state published:\n{self.log()}")
                    time.sleep(0.05)
        finally:
            client.close()
        return self

    def stop(self) -> int | None:
        """SIGTERM (a warm shutdown), SIGKILL when it does not end; its exit code."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGTERM)
        try:
            self.process.wait(STOP_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(STOP_S)
        self._close_log()
        return self.process.returncode

    def kill(self) -> None:
        assert self.process is not None
        self.process.kill()
        self.process.wait(STOP_S)
        self._close_log()

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def _close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None


def _owned_by(value: bytes | None, pid: int) -> bool:
    """The owner key names the process `pid` ("<host>/<pid>/<nonce>")."""
    return value is not None and value.decode().split("/")[1:2] == [str(pid)]
