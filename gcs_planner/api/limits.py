"""The work limits a plan request must keep (settings `max_*`), checked before it is queued.

NaN and infinities never get this far: the request models refuse them (`allow_inf_nan=False`)."""

from __future__ import annotations

from typing import Any

from gcs_planner.api.errors import field_error
from gcs_planner.api.models import PlanCreate
from gcs_planner.core.config import Settings
from gcs_planner.planning.scenario import GridTerrain, StoredTerrain, SyntheticTerrain
from gcs_planner.storage.terrains import TerrainRepository
from mission.options import MissionOptions, MissionOptionsError


def _over(loc: tuple[str, ...], value: int, name: str, limit: int) -> dict[str, Any]:
    return field_error(("body", *loc), f"{value} is over the limit {name}={limit}", "limit")


def plan_request_errors(
    request: PlanCreate, settings: Settings, terrains: TerrainRepository
) -> list[dict[str, Any]]:
    """Every limit the request breaks and every terrain id it names that is not stored."""
    errors: list[dict[str, Any]] = []
    for name, value, limit in (
        ("particles", request.particles, settings.max_particles),
        ("iterations", request.iterations, settings.max_iterations),
        ("nodes", request.nodes, settings.max_nodes),
    ):
        if value > limit:
            errors.append(_over((name,), value, f"max_{name}", limit))
    threats = len(request.scenario.threats)
    if threats > settings.max_threats:
        errors.append(_over(("scenario", "threats"), threats, "max_threats", settings.max_threats))
    terrain = request.scenario.terrain
    cells: int | None = None
    if isinstance(terrain, GridTerrain):
        cells = len(terrain.grid_m) * len(terrain.grid_m[0])
    elif isinstance(terrain, SyntheticTerrain):
        cells = terrain.synthetic.rows * terrain.synthetic.cols
    elif isinstance(terrain, StoredTerrain):
        stored = terrains.get(terrain.id)
        if stored is None:
            errors.append(
                field_error(
                    ("body", "scenario", "terrain", "id"),
                    f"no uploaded terrain {terrain.id!r}: POST /v1/terrains first",
                    "not_found",
                )
            )
        else:
            cells = stored.rows * stored.cols
    if cells is not None and cells > settings.max_grid_cells:
        errors.append(
            _over(("scenario", "terrain"), cells, "max_grid_cells", settings.max_grid_cells)
        )
    errors.extend(mission_errors(request))
    return errors


def mission_errors(request: PlanCreate) -> list[dict[str, Any]]:
    """What `MissionOptions` refuses (e.g. a frame the autopilot cannot fly), as field errors."""
    try:
        MissionOptions(**request.mission.model_dump())
    except MissionOptionsError as exc:
        return [field_error(("body", "mission", exc.field), exc.reason)]
    return []
