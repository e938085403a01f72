"""The plan job, run inside a pool worker: scenario -> terrain -> plan -> report, exports, plot.

The payload is plain JSON-able data (`build_payload`): the validated request, the database path
(stored terrains are read from it here, so large grids never cross the process pipe) and limits.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import matplotlib

from gcs_planner.exports import ExportError, render_exports
from gcs_planner.jobs.status import JobStatus
from gcs_planner.jobs.worker import JobOutcome, PathProgress, ProgressFn
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.planner import PlanOptions, PlanResult, plan
from gcs_planner.planning.problem import PlanningProblem, ScenarioLimits
from gcs_planner.planning.scenario import FileTerrain, Scenario, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.plotting import plot_plan
from gcs_planner.report import build_report
from gcs_planner.storage.db import Database
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.terrain_io import load_terrain, read_terrain_bytes
from mission.options import MissionOptions, MissionOptionsError

matplotlib.use("Agg")  # workers draw to PNG bytes, never to a screen

PLOT_NAME = "plot.png"


def build_payload(
    request: dict[str, Any], db_path: Path | str, max_cells: int, max_threats: int
) -> dict[str, Any]:
    return {
        "request": request,
        "db_path": str(db_path),
        "limits": {"max_cells": max_cells, "max_threats": max_threats},
    }


def run_plan_job(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    """Plan one request; a scenario that cannot be planned ends `failed` with "field: reason"."""
    try:
        return _run(payload, progress)
    except (ScenarioError, MissionOptionsError) as exc:
        return JobOutcome(status=JobStatus.FAILED, error=str(exc))


def _run(payload: dict[str, Any], progress: ProgressFn) -> JobOutcome:
    request: dict[str, Any] = payload["request"]
    scenario = parse_scenario(request["scenario"])
    if isinstance(scenario.terrain, FileTerrain):
        raise ScenarioError("terrain", "a file path is not accepted by the service")
    terrain = _load_terrain(scenario, payload["db_path"])
    limits = payload["limits"]
    problem = PlanningProblem.from_scenario(
        scenario,
        terrain,
        limits=ScenarioLimits(max_cells=limits["max_cells"], max_threats=limits["max_threats"]),
    )
    options = PlanOptions(
        algorithm=request["algorithm"],
        particles=request["particles"],
        iterations=request["iterations"],
        nodes=request["nodes"],
        seed=request["seed"],
    )
    mission = MissionOptions(**request["mission"])
    best_path = progress.best_path if isinstance(progress, PathProgress) else None
    result = plan(problem, options, progress, best_path)
    report = build_report(result, scenario, terrain)
    artifacts = {PLOT_NAME: _plot(problem, result)}
    if result.feasible:
        try:
            texts = render_exports(scenario, terrain, result, mission)
        except ExportError as exc:  # a feasible path the mission builder could not fly as asked
            report["export_error"] = str(exc)
        else:
            artifacts.update({name: text.encode("utf-8") for name, text in texts.items()})
    status = JobStatus.FEASIBLE if result.feasible else JobStatus.INFEASIBLE
    return JobOutcome(status=status, report=report, artifacts=artifacts)


def _load_terrain(scenario: Scenario, db_path: str) -> Terrain:
    terrains = TerrainRepository(Database(db_path))

    def lookup(terrain_id: str) -> Terrain:
        stored = terrains.file(terrain_id)
        if stored is None:
            raise KeyError(terrain_id)
        return read_terrain_bytes(stored.data, stored.filename, stored.cell_size_m)

    return load_terrain(scenario.terrain, None, stored=lookup)


def _plot(problem: PlanningProblem, result: PlanResult) -> bytes:
    buffer = io.BytesIO()
    plot_plan(problem, {"ipso": result}, buffer)
    return buffer.getvalue()
