"""The work the isolated helper does (`IsolatedRunner`): decode an uploaded DEM to its summary,
and check a plan's scenario exactly as `gcs-planner plan` does before it plans.

Top-level functions of plain, picklable arguments and results; no FastAPI. Refusals come back as
`Refusal` values, never as exception text.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs_planner.planning.errors import INVALID_SCENARIO, ScenarioError
from gcs_planner.planning.problem import PlanningProblem, ScenarioLimits
from gcs_planner.planning.scenario import FileTerrain, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.storage.db import Database
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.terrain_io import (
    GridTooLargeError,
    StoredLookup,
    load_terrain,
    read_terrain_bytes,
)

LOG = logging.getLogger(__name__)
UNPLANNABLE = "cannot be planned: a value is outside what the planner handles"


@dataclass(frozen=True)
class Refusal:
    """Why an input cannot be used: a dotted field of the scenario (or "file"), and the reason.
    `cells` is set for a grid over the cell limit (HTTP 413 for an upload)."""

    field: str
    reason: str
    status: str = INVALID_SCENARIO
    cells: int | None = None

    @classmethod
    def of(cls, error: ScenarioError) -> Refusal:
        cells = error.cells if isinstance(error, GridTooLargeError) else None
        return cls(error.field, error.reason, error.status, cells)


@dataclass(frozen=True)
class TerrainSummary:
    rows: int
    cols: int
    cell_x_m: float
    cell_y_m: float
    min_m: float
    max_m: float
    no_data_cells: int


def summarize_upload(
    data: bytes, filename: str, cell_size_m: float | None, max_cells: int
) -> TerrainSummary | Refusal:
    """Decode an uploaded DEM (shape checked from the header first) and summarise its grid."""
    try:
        terrain = read_terrain_bytes(data, filename, cell_size_m, max_cells=max_cells)
    except ScenarioError as error:
        return Refusal.of(error)
    finite = np.isfinite(terrain.elevation_m)
    no_data = int(finite.size - np.count_nonzero(finite))
    if no_data:  # refused by the caller, which reports how many
        return TerrainSummary(terrain.rows, terrain.cols, 0.0, 0.0, 0.0, 0.0, no_data)
    return TerrainSummary(
        rows=terrain.rows,
        cols=terrain.cols,
        cell_x_m=terrain.cell_x_m,
        cell_y_m=terrain.cell_y_m,
        min_m=terrain.min_m,
        max_m=terrain.max_m,
        no_data_cells=no_data,
    )


def check_scenario(
    scenario: dict[str, Any], db_path: str, max_cells: int, max_threats: int
) -> Refusal | None:
    """None when the scenario can be planned; else the first reason it cannot (the field is
    relative to the scenario: "start.agl_m", "threats[0].radius_m", "terrain.id")."""
    try:
        parsed = parse_scenario(scenario)
        if isinstance(parsed.terrain, FileTerrain):
            return Refusal("terrain", "a file path is not accepted by the service")
        terrain = load_terrain(parsed.terrain, None, stored=_stored_terrains(db_path, max_cells))
        limits = ScenarioLimits(max_cells=max_cells, max_threats=max_threats)
        PlanningProblem.from_scenario(parsed, terrain, limits=limits)
    except ScenarioError as error:
        return Refusal.of(error)
    except MemoryError:
        raise
    except Exception:  # a gap in the bounds: logged, refused without internal text
        LOG.exception("scenario check failed unexpectedly")
        return Refusal("scenario", UNPLANNABLE)
    return None


def _stored_terrains(db_path: str, max_cells: int) -> StoredLookup:
    terrains = TerrainRepository(Database(db_path))

    def lookup(terrain_id: str) -> Terrain:
        stored = terrains.file(terrain_id)
        if stored is None:
            raise KeyError(terrain_id)
        return read_terrain_bytes(stored.data, stored.filename, stored.cell_size_m, max_cells)

    return lookup
