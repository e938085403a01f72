"""Service settings, read by pydantic-settings from `GCS_PLANNER_*` environment variables.

Vehicles come from the settings only (environment, `--vehicle` or a TOML/JSON config file named by
`GCS_PLANNER_VEHICLES_FILE`), never from a request.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field, SecretStr, ValidationError, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from gcs_planner.planning.defaults import MAX_GRID_CELLS

DEFAULT_DATA_DIR = Path("data")
DB_FILE_NAME = "gcs-planner.sqlite"  # *.sqlite is git-ignored

Profile = Literal["ardupilot", "px4"]


class VehicleConfig(BaseModel):
    """A vehicle the service may upload missions to."""

    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    url: str = Field(min_length=1, description="MAVLink connection string, e.g. udpout:host:14550")
    profile: Profile = "ardupilot"
    target_system: int = Field(default=1, ge=1, le=255)
    target_component: int = Field(default=1, ge=0, le=255)
    time_scale: float = Field(
        default=1.0, gt=0, le=1000, description="vehicle seconds per wall second (a mock: speed-up)"
    )


class Settings(BaseSettings):
    """Everything the service is configured with. Limits bound the work one request may ask for."""

    model_config = SettingsConfigDict(env_prefix="GCS_PLANNER_", extra="ignore")

    data_dir: Path = DEFAULT_DATA_DIR
    db_path: Path | None = Field(
        default=None, description=f"SQLite database; default <data_dir>/{DB_FILE_NAME}"
    )
    database_url: str | None = Field(
        default=None,
        description="e.g. postgresql+psycopg://user@host/db; default the SQLite file db_path",
    )
    tokens_file: Path | None = Field(
        default=None, description="named API tokens with roles (TOML/JSON, tokens stored hashed)"
    )
    workers: int = Field(default=1, ge=1, le=64, description="plan worker processes")
    worker_niceness: int = Field(
        default=10, ge=0, le=19, description="nice value of the workers: the API stays responsive"
    )
    max_grid_cells: int = Field(default=MAX_GRID_CELLS, ge=1)
    max_particles: int = Field(default=2000, ge=1)
    max_iterations: int = Field(default=2000, ge=1)
    max_nodes: int = Field(default=100, ge=2)
    max_threats: int = Field(default=200, ge=0)
    max_upload_bytes: int = Field(default=64 * 1024 * 1024, ge=1)
    max_concurrent_jobs: int = Field(default=8, ge=1, description="plans queued or running at once")
    api_token: SecretStr | None = None
    vehicles: list[VehicleConfig] = Field(default_factory=list)
    vehicles_file: Path | None = None
    upload_timeout_s: float = Field(default=10.0, gt=0)
    upload_threads: int = Field(default=2, ge=1, le=16)
    command_timeout_s: float = Field(
        default=1.5, gt=0, le=60, description="a command is re-sent after this without an ACK"
    )
    command_retries: int = Field(default=3, ge=0, le=10, description="re-sends of a command")
    track_points: int = Field(
        default=6000, ge=1, le=1_000_000, description="positions kept per vehicle (10 Hz: 10 min)"
    )
    link_retry_max_s: float = Field(
        default=5.0, gt=0, le=300, description="longest back-off between vehicle link attempts"
    )
    replan_on_infeasible: Literal["hold", "rtl", "continue"] = Field(
        default="hold", description="what a re-planned vehicle does when no safe path exists"
    )
    broker_url: str | None = Field(
        default=None,
        description="scale-out mode: redis://host:6379/0 runs plans on Celery workers "
        "(`gcs-planner worker`) and vehicle links in `gcs-planner vehicles`; unset: one process",
    )
    redis_prefix: str = Field(
        default="gcs-planner",
        min_length=1,
        max_length=64,
        pattern=r"^[A-Za-z0-9_.:-]+$",
        description="prefix of every Redis key, channel and Celery queue of this deployment",
    )
    plan_lease_s: float = Field(
        default=15.0, gt=0, le=600, description="a worker that stops renewing a plan's lease "
        "this long is taken for dead: the plan runs again elsewhere",
    )
    sweep_interval_s: float = Field(
        default=5.0, gt=0, le=600, description="how often queued plans lost by the broker and "
        "plans of dead workers are re-enqueued",
    )

    @field_validator("api_token")
    @classmethod
    def _empty_token_is_none(cls, value: SecretStr | None) -> SecretStr | None:
        if value is not None and not value.get_secret_value():
            return None
        return value

    @property
    def scale_out(self) -> bool:
        """Plans on Celery workers and vehicle links in their own process (a broker is set)."""
        return self.broker_url is not None

    @field_validator("broker_url")
    @classmethod
    def _redis_broker(cls, value: str | None) -> str | None:
        if value is not None and not value:
            return None
        if value is not None and not value.startswith(("redis://", "rediss://")):
            raise ValueError("must be a Redis URL: redis://host:6379/0")
        return value

    @property
    def database_path(self) -> Path:
        return self.db_path if self.db_path is not None else self.data_dir / DB_FILE_NAME

    @property
    def database(self) -> str:
        """What `gcs_planner.storage.db.Database` opens: `database_url`, else the SQLite file."""
        return self.database_url or str(self.database_path)

    def all_vehicles(self) -> list[VehicleConfig]:
        """The configured vehicles: `vehicles`, then those of `vehicles_file`; names unique."""
        vehicles = list(self.vehicles)
        if self.vehicles_file is not None:
            vehicles.extend(read_vehicles_file(self.vehicles_file))
        names = [vehicle.name for vehicle in vehicles]
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise ValueError(f"vehicles: duplicate names {', '.join(duplicates)}")
        return vehicles


def read_vehicles_file(path: Path) -> list[VehicleConfig]:
    """Read `[[vehicles]]` tables from TOML or a `{"vehicles": [...]}` / `[...]` JSON file."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"vehicles_file: cannot read {path}: {exc.strerror}") from exc
    try:
        data: object = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"vehicles_file: {path} is not valid: {exc}") from exc
    entries = data.get("vehicles", []) if isinstance(data, dict) else data
    if not isinstance(entries, list):
        raise ValueError(f"vehicles_file: {path}: 'vehicles' must be a list")
    try:
        return [VehicleConfig.model_validate(entry) for entry in entries]
    except ValidationError as exc:
        raise ValueError(f"vehicles_file: {path}: {exc}") from exc


def parse_vehicle_option(text: str) -> VehicleConfig:
    """Parse the CLI form `NAME=URL[,profile]`."""
    name, sep, rest = text.partition("=")
    if not sep or not name or not rest:
        raise ValueError(f"--vehicle {text!r}: expected NAME=URL[,profile]")
    url, _, profile = rest.partition(",")
    fields: dict[str, str] = {"name": name.strip(), "url": url.strip()}
    if profile:
        fields["profile"] = profile.strip()
    try:
        return VehicleConfig.model_validate(fields)
    except ValidationError as exc:
        reasons = "; ".join(
            f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors()
        )
        raise ValueError(f"--vehicle {text!r}: {reasons}") from exc
