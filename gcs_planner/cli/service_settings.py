"""The options and settings the service's processes share (`serve`, `vehicles`): the vehicles
given on the command line, on top of the `GCS_PLANNER_*` environment, checked before anything
starts (bad input: `BadInputError`, exit 2)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs_planner.cli.errors import BadInputError

if TYPE_CHECKING:
    from gcs_planner.core.config import Settings, VehicleConfig


def add_vehicle_options(parser: argparse.ArgumentParser, purpose: str) -> None:
    """`--vehicle NAME=URL[,profile]` (repeatable) and `--vehicles-file F`."""
    parser.add_argument(
        "--vehicle",
        action="append",
        default=[],
        metavar="NAME=URL[,profile]",
        help=f"a vehicle to {purpose} (repeatable), e.g. copter=udpout:127.0.0.1:14550,ardupilot",
    )
    parser.add_argument("--vehicles-file", type=Path, help="TOML or JSON file with [[vehicles]]")


def settings_with_vehicles(args: argparse.Namespace, overrides: dict[str, Any]) -> Settings:
    """The environment's settings with `overrides` and the command line's vehicles on top;
    every vehicle's connection string checked."""
    from pydantic import ValidationError

    from gcs_planner.core.config import Settings, parse_vehicle_option

    if args.vehicles_file is not None:
        overrides = {**overrides, "vehicles_file": args.vehicles_file}
    try:
        vehicles = [parse_vehicle_option(text) for text in args.vehicle]
        settings = Settings(**overrides)
        if vehicles:
            settings = settings.model_copy(update={"vehicles": [*settings.vehicles, *vehicles]})
        check_vehicle_urls(settings.all_vehicles())
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(part) for part in first["loc"])
        raise BadInputError(f"setting {field}: {first['msg']}") from None
    except ValueError as exc:
        raise BadInputError(str(exc)) from None
    return settings


def check_vehicle_urls(vehicles: list[VehicleConfig]) -> None:
    """Refuse at start a vehicle whose connection string could never be opened."""
    from mission.link.urls import parse_url

    for vehicle in vehicles:
        try:
            parse_url(vehicle.url)
        except ValueError as exc:
            raise BadInputError(f"vehicle {vehicle.name}: {exc}") from None
