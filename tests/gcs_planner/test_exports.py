"""Exports of a planned path: the four texts, the files `plan` writes, what is flown is feasible."""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from gcs_planner.cli.errors import BadInputError
from gcs_planner.cli.export_options import DEFAULT_MAX_ITEMS, add_export_arguments, write_exports
from gcs_planner.exports import (
    ExportError,
    build_items,
    build_mission_for,
    export_files,
    render_exports,
)
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.planner import PlannerStatus, PlanOptions, PlanResult, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import Scenario, parse_scenario
from gcs_planner.planning.synthetic import synthetic_terrain
from gcs_planner.planning.terrain import Terrain
from mission.formats.qgc_plan import read_plan
from mission.formats.waypoints import read_waypoints
from mission.geodesy import LocalFrame
from mission.items import Command, Frame, MissionItem
from mission.options import MissionOptions

SCENARIO = {
    "version": 1,
    "name": "exports-test",
    "origin": {"lat_deg": -35.3632, "lon_deg": 149.1652},
    "terrain": {
        "synthetic": {
            "rows": 61,
            "cols": 61,
            "cell_size_m": 25.0,
            "base_m": 500.0,
            "peaks": 3,
            "peak_height_m": [50, 150],
            "peak_sigma_m": [150, 300],
            "seed": 3,
        }
    },
    "start": {"x_m": 100, "y_m": 100, "agl_m": 60},
    "goal": {"x_m": 1400, "y_m": 1300, "agl_m": 60},
    "threats": [{"x_m": 750, "y_m": 700, "radius_m": 150}],
    "uav": {"diameter_m": 1, "danger_margin_m": 20, "min_agl_m": 20, "max_agl_m": 200},
}


@pytest.fixture(scope="module")
def planned() -> tuple[Scenario, Terrain, PlanResult]:
    scenario = parse_scenario(SCENARIO)
    spec = scenario.terrain.synthetic  # type: ignore[union-attr]
    terrain = synthetic_terrain(spec)
    problem = PlanningProblem.from_scenario(scenario, terrain)
    result = plan(problem, PlanOptions(particles=40, iterations=30, nodes=6, seed=1))
    assert result.feasible, result.reasons
    return scenario, terrain, result


def _flown(items: list[MissionItem], scenario: Scenario, terrain: Terrain) -> np.ndarray:
    """Take-off point and waypoints from the items, as local [x, y, alt_amsl] (frame 6)."""
    home = items[0]
    nav = [items[1], *[it for it in items[2:] if it.command == Command.NAV_WAYPOINT]]
    assert {it.frame for it in nav} == {Frame.GLOBAL_RELATIVE_ALT_INT}
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    x, y = frame.to_local([it.lat_deg for it in nav], [it.lon_deg for it in nav])
    return np.column_stack([x, y, [it.z + home.z for it in nav]])


def test_render_exports_texts(planned: tuple[Scenario, Terrain, PlanResult]) -> None:
    scenario, terrain, result = planned
    texts = render_exports(scenario, terrain, result, MissionOptions(speed_m_s=10.0))
    assert set(texts) == {
        "mission.waypoints",
        "mission.plan",
        "path.geojson",
        "path.kml",
        "fence.waypoints",  # no rally.waypoints: the scenario has no rally points
    }
    items = read_waypoints(texts["mission.waypoints"])
    assert items == build_items(scenario, terrain, result, MissionOptions(speed_m_s=10.0))
    assert [it.command for it in items[:3]] == [16, 22, 178]
    assert items[-1].command == Command.NAV_RETURN_TO_LAUNCH
    plan_file = read_plan(texts["mission.plan"])
    assert plan_file.firmware_type == 3 and plan_file.cruise_speed_m_s == 10.0
    assert [dataclasses.replace(it, current=0) for it in plan_file.items] == items

    geo = json.loads(texts["path.geojson"])
    line, *points = geo["features"]
    assert line["geometry"]["type"] == "LineString"
    assert len(line["geometry"]["coordinates"]) == len(result.path_local)
    positioned = [it for it in items if it.x != 0 or it.y != 0]
    assert len(points) == len(positioned)
    assert points[0]["properties"]["command_name"] == "HOME"
    lon, lat, alt = points[-1]["geometry"]["coordinates"]
    assert (round(lat * 1e7), round(lon * 1e7)) == (items[-2].x, items[-2].y)
    assert alt == pytest.approx(float(result.path_local[-1, 2]), abs=0.01)

    kml = ET.fromstring(texts["path.kml"])
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    placemarks = kml.findall(".//k:Placemark", ns)
    assert len(placemarks) == 1 + len(positioned)
    assert kml.find(".//k:LineString/k:altitudeMode", ns).text == "absolute"  # type: ignore[union-attr]


def test_flown_polyline_passes_the_core_checker(
    planned: tuple[Scenario, Terrain, PlanResult],
) -> None:
    scenario, terrain, result = planned
    checker = PathChecker(PlanningProblem.from_scenario(scenario, terrain))
    for tolerance_m in (2.0, 50.0, 500.0):
        options = MissionOptions(tolerance_m=tolerance_m)
        items = build_items(scenario, terrain, result, options)
        check = checker.check(_flown(items, scenario, terrain))
        assert check.feasible, (tolerance_m, check.reasons)
    few = build_mission_for(scenario, terrain, result, MissionOptions(tolerance_m=500.0))
    assert len(few.path_indices) < len(result.path_local) / 4


def test_px4_plan_and_terrain_fallback(planned: tuple[Scenario, Terrain, PlanResult]) -> None:
    scenario, terrain, result = planned
    texts = render_exports(scenario, terrain, result, MissionOptions(autopilot="px4"))
    assert json.loads(texts["mission.plan"])["mission"]["firmwareType"] == 12
    terrain_items = build_items(scenario, terrain, result, MissionOptions(alt_frame="terrain"))
    assert {it.frame for it in terrain_items[1:-1]} == {Frame.GLOBAL_TERRAIN_ALT_INT}


def _args(tmp_path: Path, *extra: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_export_arguments(parser)
    (tmp_path / "out").mkdir(exist_ok=True)
    return parser.parse_args(
        [
            "--waypoints",
            str(tmp_path / "out" / "m.waypoints"),
            "--qgc-plan",
            str(tmp_path / "m.plan"),
            "--geojson",
            str(tmp_path / "p.geojson"),
            "--kml",
            str(tmp_path / "p.kml"),
            *extra,
        ]
    )


def test_write_exports_writes_the_requested_files(
    planned: tuple[Scenario, Terrain, PlanResult], tmp_path: Path
) -> None:
    scenario, terrain, result = planned
    args = _args(tmp_path, "--autopilot", "px4", "--speed-m-s", "12", "--end", "land")
    written = write_exports(args, scenario, terrain, result)
    assert sorted(p.name for p in written) == ["m.plan", "m.waypoints", "p.geojson", "p.kml"]
    items = read_waypoints((tmp_path / "out" / "m.waypoints").read_text())
    assert items[-1].command == Command.NAV_LAND
    assert any(it.command == Command.DO_CHANGE_SPEED and it.param2 == 12.0 for it in items)
    assert json.loads((tmp_path / "m.plan").read_text())["mission"]["firmwareType"] == 12


def test_only_requested_files_are_written(
    planned: tuple[Scenario, Terrain, PlanResult], tmp_path: Path
) -> None:
    scenario, terrain, result = planned
    parser = argparse.ArgumentParser()
    add_export_arguments(parser)
    args = parser.parse_args(["--qgc-plan", str(tmp_path / "only.plan")])
    assert write_exports(args, scenario, terrain, result) == [tmp_path / "only.plan"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["only.plan"]
    assert write_exports(parser.parse_args([]), scenario, terrain, result) == []


def test_infeasible_plan_exports_nothing(
    planned: tuple[Scenario, Terrain, PlanResult],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    scenario, terrain, result = planned
    infeasible = dataclasses.replace(result, status=PlannerStatus.INFEASIBLE)
    assert write_exports(_args(tmp_path), scenario, terrain, infeasible) == []
    assert "no feasible path" in capsys.readouterr().err
    assert list(tmp_path.rglob("*.*")) == []
    with pytest.raises(ValueError, match="not feasible"):
        render_exports(scenario, terrain, infeasible, MissionOptions())


def test_px4_terrain_is_bad_input(
    planned: tuple[Scenario, Terrain, PlanResult], tmp_path: Path
) -> None:
    scenario, terrain, result = planned
    args = _args(tmp_path, "--autopilot", "px4", "--alt-frame", "terrain")
    with pytest.raises(BadInputError, match="--alt-frame"):
        write_exports(args, scenario, terrain, result)
    args = _args(tmp_path, "--tolerance-m", "0")
    with pytest.raises(BadInputError, match="--tolerance-m"):
        write_exports(args, scenario, terrain, result)
    assert list(tmp_path.rglob("*.*")) == []


def test_too_many_items_is_bad_input(
    planned: tuple[Scenario, Terrain, PlanResult], tmp_path: Path
) -> None:
    scenario, terrain, result = planned
    args = _args(tmp_path, "--tolerance-m", "0.01", "--max-items", "5")
    with pytest.raises(BadInputError, match="max_items"):
        write_exports(args, scenario, terrain, result)


def test_export_files_is_a_core_function_with_its_own_error(
    planned: tuple[Scenario, Terrain, PlanResult], tmp_path: Path
) -> None:
    scenario, terrain, result = planned
    options = MissionOptions()
    target = tmp_path / "m.waypoints"
    assert export_files(scenario, terrain, result, options, {"mission.waypoints": target}) == [
        target
    ]
    assert read_waypoints(target.read_text()) == build_items(scenario, terrain, result, options)
    missing = {"path.kml": tmp_path / "no-such-folder" / "p.kml"}
    with pytest.raises(ExportError, match="cannot write"):
        export_files(scenario, terrain, result, options, missing)
    infeasible = dataclasses.replace(result, status=PlannerStatus.INFEASIBLE)
    with pytest.raises(ExportError, match="not feasible"):
        export_files(scenario, terrain, infeasible, options, {"path.kml": tmp_path / "p.kml"})
    with pytest.raises(ExportError, match="unknown exports"):
        export_files(scenario, terrain, result, options, {"mission.csv": tmp_path / "m.csv"})


def test_exports_do_not_depend_on_the_cli() -> None:
    code = (
        "import sys, gcs_planner.exports\n"
        "print(sorted(m for m in sys.modules if m.startswith('gcs_planner.cli')))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_the_cli_default_item_cap_is_the_mission_packages() -> None:
    from mission.options import DEFAULT_MAX_ITEMS as MISSION_DEFAULT

    assert DEFAULT_MAX_ITEMS == MISSION_DEFAULT
