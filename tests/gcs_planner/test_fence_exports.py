"""A plan's fence and rally exports: the files, the .plan sections, the report, and a plan
whose own fence it would breach exporting nothing."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gcs_planner.exports import ExportError, _build_mission, export_files, render_exports
from gcs_planner.plan_fence import plan_fence, problem_for
from gcs_planner.planning.fence import Fence, FenceCircle, check_path_in_fence
from gcs_planner.planning.planner import PlanOptions, PlanResult, plan
from gcs_planner.planning.scenario import Scenario, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.report import build_report
from gcs_planner.terrain_io import load_terrain
from mission.formats.fence_files import read_fence_waypoints, read_rally_waypoints
from mission.formats.qgc_fence import rally_json
from mission.formats.qgc_plan import read_plan
from mission.formats.waypoints import read_waypoints
from mission.geodesy import LocalFrame
from mission.geofence import fence_from_items, rally_from_items
from mission.options import MissionOptions

from .test_exports import SCENARIO

RALLY = [{"x_m": 200.0, "y_m": 300.0, "agl_m": 40.0}, {"x_m": 1300.0, "y_m": 1200.0, "agl_m": 55}]


def _planned(data: dict[str, object]) -> tuple[Scenario, Terrain, PlanResult]:
    scenario = parse_scenario(data)
    terrain = load_terrain(scenario.terrain, None)
    result = plan(
        problem_for(scenario, terrain), PlanOptions(particles=40, iterations=30, nodes=6, seed=1)
    )
    assert result.feasible, result.reasons
    return scenario, terrain, result


@pytest.fixture(scope="module")
def with_rally() -> tuple[Scenario, Terrain, PlanResult]:
    return _planned({**SCENARIO, "rally": RALLY})


def test_fence_and_rally_files_and_plan_sections(
    with_rally: tuple[Scenario, Terrain, PlanResult],
) -> None:
    scenario, terrain, result = with_rally
    texts = render_exports(scenario, terrain, result, MissionOptions())
    fence = fence_from_items(read_fence_waypoints(texts["fence.waypoints"]))
    [polygon] = fence.polygons
    assert polygon.inclusion and len(polygon.vertices_deg) == 4  # the terrain's extent
    [circle] = fence.circles
    assert circle.radius_m == 150.0 and not circle.inclusion
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    x, y = frame.to_local(circle.lat_deg, circle.lon_deg)
    assert (float(x), float(y)) == pytest.approx((750.0, 700.0), abs=0.02)

    mission = read_waypoints(texts["mission.waypoints"])
    home_amsl_m = mission[0].z
    rally = rally_from_items(read_rally_waypoints(texts["rally.waypoints"]))
    assert len(rally) == 2
    for point, spec in zip(rally, RALLY, strict=True):
        px, py = frame.to_local(point.lat_deg, point.lon_deg)
        assert (float(px), float(py)) == pytest.approx((spec["x_m"], spec["y_m"]), abs=0.02)
        ground_m = float(terrain.height_at(np.array(spec["x_m"]), np.array(spec["y_m"])))
        assert point.alt_rel_m == pytest.approx(ground_m + spec["agl_m"] - home_amsl_m, abs=2e-3)

    plan_file = read_plan(texts["mission.plan"])
    assert plan_file.fence() == fence
    assert rally_json(plan_file.rally()) == rally_json(rally)  # the items' float32 altitudes


def test_the_flown_mission_stays_inside_the_fence(
    with_rally: tuple[Scenario, Terrain, PlanResult],
) -> None:
    scenario, terrain, result = with_rally
    fence = plan_fence(scenario, terrain, result).fence
    for tolerance_m in (2.0, 200.0):
        options = MissionOptions(tolerance_m=tolerance_m)
        mission = _build_mission(
            scenario, terrain, result, options, problem_for(scenario, terrain), fence
        )
        assert check_path_in_fence(mission.flown_local, fence).inside


def test_the_mission_builder_keeps_the_legs_out_of_the_fence_circles() -> None:
    """No threat (so the checker alone would fly straight across) but a fence circle inside
    the bend of the path: the simplified legs must go round it."""
    flat = {"grid_m": [[500.0] * 61] * 61, "cell_size_m": 25}
    goal = {"x_m": 1400.0, "y_m": 100.0, "agl_m": 60.0}
    scenario = parse_scenario({**SCENARIO, "threats": [], "terrain": flat, "goal": goal})
    terrain = load_terrain(scenario.terrain, None)
    t = np.linspace(0.0, np.pi, 200)  # a half ellipse from the start over to the goal
    path = np.column_stack([750 - 650 * np.cos(t), 100 + 600 * np.sin(t), np.full(t.size, 560.0)])
    path[0], path[-1] = [100.0, 100.0, 560.0], [1400.0, 100.0, 560.0]
    result = SimpleNamespace(feasible=True, path_local=path)
    fence = Fence(
        polygon_m=np.array([[0.0, 0.0], [1500.0, 0.0], [1500.0, 1500.0], [0.0, 1500.0]]),
        circles=[FenceCircle(0, 750.0, 150.0, 100.0)],  # across the chord, inside the bend
    )
    assert check_path_in_fence(path, fence).inside
    options = MissionOptions(tolerance_m=1000.0)
    problem = problem_for(scenario, terrain)
    mission = _build_mission(scenario, terrain, result, options, problem, fence)
    assert check_path_in_fence(mission.flown_local, fence).inside
    assert len(mission.path_indices) > 2
    no_fence = Fence(polygon_m=fence.polygon_m)
    straight = _build_mission(scenario, terrain, result, options, problem, no_fence)
    assert len(straight.path_indices) == 2  # what the fence prevented
    assert not check_path_in_fence(straight.flown_local, fence).inside


def test_a_plan_that_breaches_its_own_fence_is_a_defect_and_exports_nothing(
    with_rally: tuple[Scenario, Terrain, PlanResult], tmp_path: Path
) -> None:
    scenario, terrain, result = with_rally
    # A boundary that holds start and goal but not the planned detour round the threat.
    narrow = [[50.0, 50.0], [120.0, 50.0], [1450.0, 1280.0], [1450.0, 1350.0], [1380.0, 1350.0],
              [50.0, 120.0]]  # fmt: skip
    bounded = scenario.model_copy(update={"boundary": [tuple(v) for v in narrow]})
    check = plan_fence(bounded, terrain, result).check
    assert not check.inside and "boundary" in check.reasons[0]
    outputs = {"mission.waypoints": tmp_path / "m.waypoints", "fence.waypoints": tmp_path / "f"}
    with pytest.raises(ExportError, match="defect: the planned path breaches its own fence"):
        export_files(bounded, terrain, result, MissionOptions(), outputs)
    assert list(tmp_path.iterdir()) == []
    report = build_report(result, bounded, terrain)
    assert report["fence"]["path_inside"] is False and report["fence"]["reasons"]


def test_report_fence_and_rally(with_rally: tuple[Scenario, Terrain, PlanResult]) -> None:
    scenario, terrain, result = with_rally
    report = json.loads(json.dumps(build_report(result, scenario, terrain)))
    fence = report["fence"]
    assert fence["path_inside"] is True and fence["left_out"] == [] and fence["reasons"] == []
    assert [c["threat"] for c in fence["circles"]] == [0]
    assert fence["circles"][0]["radius_m"] == 150.0
    [polygon] = fence["polygons"]
    assert polygon["source"] == "terrain extent" and polygon["inclusion"] is True
    assert polygon["vertices_m"][2] == [terrain.width_m, terrain.height_m]
    assert [(r["x_m"], r["agl_m"]) for r in report["rally"]] == [(200.0, 40.0), (1300.0, 55.0)]
    items = read_rally_waypoints(
        render_exports(scenario, terrain, result, MissionOptions())["rally.waypoints"]
    )
    assert [r["alt_rel_m"] for r in report["rally"]] == pytest.approx([i.z for i in items])


def test_a_threat_flown_over_is_left_out_of_the_fence_in_report_and_files() -> None:
    low = {"x_m": 750.0, "y_m": 700.0, "radius_m": 150.0, "top_m": 400.0}  # below the terrain
    scenario, terrain, result = _planned({**SCENARIO, "threats": [low]})
    report = build_report(result, scenario, terrain)
    assert report["fence"]["circles"] == []
    [out] = report["fence"]["left_out"]
    assert out["threat"] == 0 and "flies over" in out["reason"]
    texts = render_exports(scenario, terrain, result, MissionOptions())
    assert fence_from_items(read_fence_waypoints(texts["fence.waypoints"])).circles == ()


def test_an_infeasible_plan_has_no_fence_but_its_rally_points(
    with_rally: tuple[Scenario, Terrain, PlanResult],
) -> None:
    import dataclasses

    from gcs_planner.planning.planner import PlannerStatus

    scenario, terrain, result = with_rally
    infeasible = dataclasses.replace(result, status=PlannerStatus.INFEASIBLE)
    report = build_report(infeasible, scenario, terrain)
    assert report["fence"] is None and len(report["rally"]) == 2
    assert build_report(result)["fence"] is None  # without the scenario and its terrain


def test_no_rally_points_write_an_empty_rally_file(tmp_path: Path) -> None:
    scenario, terrain, result = _planned(SCENARIO)
    target = tmp_path / "r.waypoints"
    export_files(scenario, terrain, result, MissionOptions(), {"rally.waypoints": target})
    assert target.read_text() == "QGC WPL 110\n"
    assert read_rally_waypoints(target.read_text()) == []
