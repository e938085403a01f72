"""Settings from GCS_PLANNER_* variables, vehicles from options and files."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from gcs_planner.core.config import (
    DB_FILE_NAME,
    Settings,
    VehicleConfig,
    parse_vehicle_option,
    read_vehicles_file,
)


def test_environment_variables_set_every_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GCS_PLANNER_WORKERS", "3")
    monkeypatch.setenv("GCS_PLANNER_MAX_PARTICLES", "77")
    monkeypatch.setenv("GCS_PLANNER_MAX_UPLOAD_BYTES", "1234")
    monkeypatch.setenv("GCS_PLANNER_API_TOKEN", "s3cr3t-value")
    monkeypatch.setenv("GCS_PLANNER_VEHICLES", '[{"name": "a", "url": "udpout:1.2.3.4:14550"}]')
    settings = Settings()
    assert (settings.workers, settings.max_particles, settings.max_upload_bytes) == (3, 77, 1234)
    assert settings.api_token is not None
    assert settings.api_token.get_secret_value() == "s3cr3t-value"
    assert settings.vehicles == [VehicleConfig(name="a", url="udpout:1.2.3.4:14550")]
    assert "s3cr3t-value" not in repr(settings)


def test_database_defaults_under_the_data_folder(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("GCS_PLANNER_DB_PATH", raising=False)
    assert Settings(data_dir=Path("/srv/x")).database_path == Path("/srv/x") / DB_FILE_NAME
    assert Settings(db_path=Path("/tmp/a.db")).database_path == Path("/tmp/a.db")


def test_an_empty_token_means_no_token(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GCS_PLANNER_API_TOKEN", "")
    assert Settings().api_token is None


def test_vehicle_option_parsing() -> None:
    vehicle = parse_vehicle_option("copter=udpout:127.0.0.1:14550,px4")
    assert (vehicle.name, vehicle.url, vehicle.profile) == (
        "copter",
        "udpout:127.0.0.1:14550",
        "px4",
    )
    assert parse_vehicle_option("plane=tcp:10.0.0.2:5760").profile == "ardupilot"
    for bad in ("nourl", "=udpout:x:1", "a=", "a b=udpout:x:1", "a=udpout:x:1,betaflight"):
        with pytest.raises(ValueError, match="--vehicle"):
            parse_vehicle_option(bad)


def test_vehicles_files_in_toml_and_json(tmp_path: Path) -> None:
    toml = tmp_path / "vehicles.toml"
    toml.write_text('[[vehicles]]\nname = "a"\nurl = "udpout:h:1"\nprofile = "px4"\n')
    json_file = tmp_path / "vehicles.json"
    json_file.write_text('[{"name": "b", "url": "tcp:h:2"}]')
    assert [v.name for v in read_vehicles_file(toml)] == ["a"]
    assert [v.url for v in read_vehicles_file(json_file)] == ["tcp:h:2"]
    settings = Settings(vehicles=[VehicleConfig(name="c", url="x")], vehicles_file=toml)
    assert [v.name for v in settings.all_vehicles()] == ["c", "a"]


def test_bad_vehicle_configuration_is_named(tmp_path: Path) -> None:
    broken = tmp_path / "v.toml"
    broken.write_text("[[vehicles]\n")
    with pytest.raises(ValueError, match="not valid"):
        read_vehicles_file(broken)
    with pytest.raises(ValueError, match="cannot read"):
        read_vehicles_file(tmp_path / "missing.toml")
    missing_url = tmp_path / "v.json"
    missing_url.write_text('{"vehicles": [{"name": "a"}]}')
    with pytest.raises(ValueError, match="url"):
        read_vehicles_file(missing_url)
    twice = Settings(vehicles=[VehicleConfig(name="a", url="x"), VehicleConfig(name="a", url="y")])
    with pytest.raises(ValueError, match="duplicate names a"):
        twice.all_vehicles()


def test_scale_out_needs_a_redis_broker_url() -> None:
    assert not Settings().scale_out
    assert not Settings(broker_url="").scale_out  # an empty variable means unset
    assert Settings(broker_url="redis://127.0.0.1:6379/0").scale_out
    with pytest.raises(ValidationError, match="must be a Redis URL"):
        Settings(broker_url="amqp://guest@127.0.0.1//")
    with pytest.raises(ValidationError, match="redis_prefix"):
        Settings(redis_prefix="two words")
