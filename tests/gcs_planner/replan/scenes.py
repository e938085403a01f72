"""A flat test world that matches the flying mock's (flat at the home altitude): a scenario
whose local frame puts the mock's HOME at (START_X_M, START_Y_M), and the mission it flies."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from gcs_planner.planning.scenario import Scenario, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.terrain_io import load_terrain
from mission.items import MissionItem
from mission.mock.kinematics import moved
from tests.mission.mock.flying import HOME, mission

START_X_M, START_Y_M = 500.0, 500.0
CELL_M, SIDE_CELLS = 50.0, 81  # 4 km square
CRUISE_ALT_M = 60.0  # above home
GOAL_M = (3000.0, 500.0)  # 2.5 km east of home


def scenario_data(goal_m: tuple[float, float] = GOAL_M) -> dict[str, Any]:
    lat, lon = moved(HOME[0], HOME[1], -START_Y_M, -START_X_M)
    grid = [[HOME[2]] * SIDE_CELLS for _ in range(SIDE_CELLS)]
    return {
        "version": 1,
        "name": "flat-replan",
        "origin": {"lat_deg": lat, "lon_deg": lon},
        "terrain": {"grid_m": grid, "cell_size_m": CELL_M},
        "start": {"x_m": START_X_M, "y_m": START_Y_M, "agl_m": CRUISE_ALT_M},
        "goal": {"x_m": goal_m[0], "y_m": goal_m[1], "agl_m": CRUISE_ALT_M},
        "threats": [],
        "uav": {"diameter_m": 2.0, "danger_margin_m": 20.0, "min_agl_m": 30.0, "max_agl_m": 120.0},
    }


def flat_scenario(goal_m: tuple[float, float] = GOAL_M) -> tuple[Scenario, Terrain]:
    scenario = parse_scenario(scenario_data(goal_m))
    return scenario, load_terrain(scenario.terrain, None)


def write_scenario(path: Path, goal_m: tuple[float, float] = GOAL_M) -> Path:
    path.write_text(json.dumps(scenario_data(goal_m)), encoding="utf-8")
    return path


def straight_mission(profile: str, goal_m: tuple[float, float] = GOAL_M, speed_m_s: float = 15.0
                     ) -> list[MissionItem]:  # fmt: skip
    """Take-off at home, straight to the goal at the cruise altitude, land there."""
    north, east = goal_m[1] - START_Y_M, goal_m[0] - START_X_M
    return mission([(north, east, CRUISE_ALT_M)], end="land", speed_m_s=speed_m_s,
                   home_item=profile == "ardupilot")  # fmt: skip


def waypoint_mission(profile: str, step_m: float = 250.0, speed_m_s: float = 15.0
                     ) -> list[MissionItem]:  # fmt: skip
    """The straight mission with a waypoint every `step_m` along the line."""
    east_to_goal = GOAL_M[0] - START_X_M
    points = [(GOAL_M[1] - START_Y_M, e, CRUISE_ALT_M) for e in
              [*list(_steps(step_m, east_to_goal)), east_to_goal]]  # fmt: skip
    return mission(points, end="land", speed_m_s=speed_m_s, home_item=profile == "ardupilot")


def _steps(step_m: float, until_m: float) -> list[float]:
    count = int(until_m // step_m)
    return [step_m * (i + 1) for i in range(count) if step_m * (i + 1) < until_m - 1.0]
