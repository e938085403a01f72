"""Mission exports for `gcs-planner plan`: options and writers (filled by the missions work)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --waypoints/--qgc-plan/--geojson/--kml and the mission options to `plan`."""


def write_exports(args: argparse.Namespace, scenario: Any, terrain: Any, result: Any) -> list[Path]:
    """Write the files the export options ask for; return their paths."""
    return []
