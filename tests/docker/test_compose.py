"""docker/compose.yaml and the Dockerfile run only commands and settings the product has.

No Docker engine runs on the project's machines, so the files are checked against the CLI's own
parser and the settings model: every `gcs-planner` command line of every service (both
topologies) parses, every `GCS_PLANNER_*` variable is a setting, every dependency is a service.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from gcs_planner.cli.app import build_parser
from gcs_planner.core.config import Settings

DOCKER = Path(__file__).resolve().parents[2] / "docker"
COMPOSE = yaml.safe_load((DOCKER / "compose.yaml").read_text(encoding="utf-8"))
SERVICES: dict[str, Any] = COMPOSE["services"]


def _command_lines() -> list[tuple[str, list[str]]]:
    lines = [(name, [str(part) for part in service["command"]]) for name, service in
             SERVICES.items() if "command" in service]  # fmt: skip
    dockerfile = (DOCKER / "Dockerfile").read_text(encoding="utf-8")
    cmd = re.search(r"^CMD (\[.*\])$", dockerfile, re.MULTILINE)
    assert cmd is not None, "the Dockerfile has no CMD in exec form"
    lines.append(("Dockerfile CMD", json.loads(cmd.group(1))))
    return lines


COMMAND_LINES = [(name, argv) for name, argv in _command_lines() if argv[0] == "gcs-planner"]


def test_both_topologies_are_in_the_file() -> None:
    scale_out = {name for name, s in SERVICES.items() if "scale-out" in s.get("profiles", [])}
    assert {"api", "worker", "vehicles", "postgres", "redis", "fleet-vehicle"} <= scale_out
    assert SERVICES["api"]["deploy"]["replicas"] == 2
    assert SERVICES["worker"]["deploy"]["replicas"] == 2
    assert "profiles" not in SERVICES["planner"]  # `docker compose up` is the one-machine service
    product = {name for name, _ in COMMAND_LINES}
    assert {"planner", "vehicle", "api", "worker", "vehicles", "Dockerfile CMD"} <= product


@pytest.mark.parametrize(("service", "argv"), COMMAND_LINES, ids=[n for n, _ in COMMAND_LINES])
def test_every_command_exists_in_the_cli(service: str, argv: list[str]) -> None:
    try:
        args = build_parser().parse_args(argv[1:])
    except SystemExit as exc:  # argparse refused the command or an option
        pytest.fail(f"{service}: `{' '.join(argv)}` is not a valid command line ({exc})")
    assert callable(getattr(args, "handler", None)), f"{service}: {argv[1]} has no handler"


def test_every_setting_the_file_passes_exists() -> None:
    fields = set(Settings.model_fields)
    for name, service in SERVICES.items():
        for variable in service.get("environment", {}) or {}:
            if variable.startswith("GCS_PLANNER_"):
                field = variable.removeprefix("GCS_PLANNER_").lower()
                assert field in fields, f"{name}: {variable} is not a setting"


def test_every_dependency_is_a_service() -> None:
    for name, service in SERVICES.items():
        for dependency in service.get("depends_on", []) or []:
            assert dependency in SERVICES, f"{name} depends on unknown {dependency}"


def test_scale_out_services_share_one_database_and_broker() -> None:
    environments = [SERVICES[name]["environment"] for name in ("api", "worker", "vehicles")]
    assert all(env == environments[0] for env in environments)
    assert environments[0]["GCS_PLANNER_BROKER_URL"].startswith("redis://redis:")
    assert environments[0]["GCS_PLANNER_DATABASE_URL"].startswith("postgresql+psycopg://")
