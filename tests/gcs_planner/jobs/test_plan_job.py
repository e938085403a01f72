"""The plan job in-process: the real planner, report, exports and plot; bad scenarios fail named."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs_planner.api.models import PlanCreate
from gcs_planner.jobs.plan_job import build_payload, run_plan_job
from gcs_planner.storage.db import Database
from gcs_planner.storage.terrains import TerrainRecord, TerrainRepository
from mission.formats.waypoints import read_waypoints
from tests.gcs_planner.api.support import plan_body, scenario

# fence.waypoints: every feasible plan has a fence; no rally.waypoints: no rally points here.
EXPORTS = {"mission.waypoints", "mission.plan", "path.geojson", "path.kml", "fence.waypoints"}


def payload(tmp_path: Path, **overrides: Any) -> dict[str, Any]:
    request = PlanCreate.model_validate(plan_body(**overrides)).model_dump(mode="json")
    db = Database(tmp_path / "db.sqlite")
    db.create_schema()
    return build_payload(request, db.path, max_cells=1_000_000, max_threats=10)


def test_a_feasible_plan_has_report_exports_and_plot(tmp_path: Path) -> None:
    steps: list[tuple[int, int, float]] = []
    outcome = run_plan_job(payload(tmp_path), lambda i, n, c: steps.append((i, n, c)))
    assert outcome.status == "feasible", outcome
    assert [step[0] for step in steps] == list(range(1, 11)) and steps[-1][1] == 10
    assert outcome.report is not None and outcome.report
    assert set(outcome.artifacts) == EXPORTS | {"plot.png"}
    assert outcome.artifacts["plot.png"].startswith(b"\x89PNG")
    assert len(read_waypoints(outcome.artifacts["mission.waypoints"].decode())) >= 4


def test_a_stored_terrain_is_read_from_the_database(tmp_path: Path) -> None:
    job = payload(tmp_path, scenario=scenario({"id": "t1"}))
    buffer = io.BytesIO()
    np.save(buffer, np.full((40, 40), 200.0))
    record = TerrainRecord("t1", "now", "flat.npy", 25.0, 40, 40, 25.0, 25.0, 200.0, 200.0)
    TerrainRepository(Database(Path(job["db_path"]))).create(record, buffer.getvalue())
    outcome = run_plan_job(job, lambda i, n, c: None)
    assert outcome.status == "feasible", outcome


def test_an_unknown_stored_terrain_fails_named(tmp_path: Path) -> None:
    outcome = run_plan_job(payload(tmp_path, scenario=scenario({"id": "gone"})), lambda *a: None)
    assert outcome.status == "failed"
    assert outcome.error is not None and outcome.error.startswith("terrain.id:")


def test_a_start_outside_the_agl_band_fails_with_field_and_reason(tmp_path: Path) -> None:
    site = scenario()
    site["start"]["agl_m"] = 5.0
    outcome = run_plan_job(payload(tmp_path, scenario=site), lambda *a: None)
    assert outcome.status == "failed" and outcome.artifacts == {}
    assert outcome.error is not None and outcome.error.startswith("start.agl_m:")


def test_an_infeasible_plan_has_a_plot_but_no_mission(tmp_path: Path) -> None:
    site = scenario()
    # a wall of unbounded threats across the map, leaving only the start and goal corners
    site["threats"] = [
        {"x_m": 500.0, "y_m": y, "radius_m": 120.0, "top_m": None} for y in range(0, 1000, 100)
    ]
    outcome = run_plan_job(payload(tmp_path, scenario=site), lambda *a: None)
    assert outcome.status == "infeasible", outcome.error
    assert set(outcome.artifacts) == {"plot.png"}
    assert outcome.report is not None


def test_a_progress_exception_propagates_for_cancellation(tmp_path: Path) -> None:
    class StopPlanningError(Exception):
        pass

    def progress(iteration: int, of: int, best: float) -> None:
        if iteration == 3:
            raise StopPlanningError

    with pytest.raises(StopPlanningError):
        run_plan_job(payload(tmp_path), progress)
