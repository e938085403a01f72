"""Benchmark scenarios: the built-in default over the bundled Jacksboro DEM, or a scenario file.

The default is the product's demo scenario, so it works on any install (matplotlib ships the
DEM, 344 x 403 cells of about 74.5 m x 92.8 m): a 19.4 km flight past six threats.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gcs_planner.planning.defaults import demo_scenario_data
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.scenario import Scenario, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.terrain_io import load_scenario_file, load_terrain


def default_scenario_data() -> dict[str, Any]:
    """The product's demo scenario (`gcs_planner.planning.defaults`): Jacksboro DEM, six
    threats across the straight line (one with a finite top)."""
    return demo_scenario_data()


@dataclass(frozen=True)
class BenchScenario:
    scenario: Scenario
    terrain: Terrain
    problem: PlanningProblem
    source: str  # the file it came from, or "builtin:jacksboro"


def load_bench_scenario(path: Path | None) -> BenchScenario:
    """The scenario in `path` (relative terrain paths resolve against its folder), or the
    built-in Jacksboro one. Raises ScenarioError naming the field when it cannot be used."""
    if path is None:
        scenario = parse_scenario(default_scenario_data())
        terrain = load_terrain(scenario.terrain, None)
        source = "builtin:jacksboro"
    else:
        if not path.is_file():
            raise ScenarioError("--scenario", f"no such file: {path}")
        scenario, terrain = load_scenario_file(path)
        source = str(path)
    problem = PlanningProblem.from_scenario(scenario, terrain)
    return BenchScenario(scenario, terrain, problem, source)
