"""The new plan of a re-plan (no link): infeasible when the vehicle is in or heading into a
zone it cannot turn away from; otherwise an AMSL mission from the take-over point that the
exact checker passes, ArduPilot keeping its home item and PX4 flagging its first item."""

from __future__ import annotations

import numpy as np
import pytest

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.replan.conflict import Cylinder, leg_clearance_m
from gcs_planner.replan.mission_map import map_mission
from gcs_planner.replan.planning import changed_scenario, plan_from, threats_of
from gcs_planner.replan.start import project_start
from mission.geodesy import LocalFrame
from mission.items import Frame, MissionItem
from tests.gcs_planner.replan.scenes import (
    CRUISE_ALT_M,
    START_Y_M,
    flat_scenario,
    straight_mission,
)
from tests.mission.mock.flying import HOME

ALT = HOME[2] + CRUISE_ALT_M
HOME_ITEM = MissionItem.home(*HOME)


def flat(x_m: float, y_m: float) -> float:
    return HOME[2]


def start_at(x_m: float, speed_m_s: float = 15.0, lead_s: float = 4.0):  # type: ignore[no-untyped-def]
    return project_start(np.array([x_m, START_Y_M, ALT]), (speed_m_s, 0.0), lead_s, flat,
                         (30.0, 120.0))  # fmt: skip


def test_threats_are_added_and_removed() -> None:
    scenario, _ = flat_scenario()
    one = changed_scenario(scenario, [Cylinder(1.0, 2.0, 3.0), Cylinder(4.0, 5.0, 6.0, 700.0)])
    assert [(t.x_m, t.radius_m, t.top_m) for t in one.threats] == [(1.0, 3.0, None),
                                                                   (4.0, 6.0, 700.0)]  # fmt: skip
    two = changed_scenario(one, [], removed=[0])
    assert [t.x_m for t in two.threats] == [4.0]
    with pytest.raises(ScenarioError, match="no threat 5"):
        changed_scenario(one, [], removed=[5])


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_a_threat_ahead_gets_a_verified_amsl_mission_from_the_takeover_point(profile: str) -> None:
    scenario, terrain = flat_scenario()
    threat = Cylinder(1400.0, START_Y_M, 150.0)
    new_scenario = changed_scenario(scenario, [threat])
    start = start_at(800.0)
    home = HOME_ITEM if profile == "ardupilot" else None
    new = plan_from(new_scenario, terrain, start, profile, home, 15.0, "land")
    assert new.feasible, new.reason
    assert leg_clearance_m(new.path_m, [threat], 2.0).min() > 0
    problem = PlanningProblem.from_scenario(new_scenario.model_copy(
        update={"start": scenario.start}), terrain)  # fmt: skip
    assert PathChecker(problem).check(new.path_m).feasible
    first = new.items[new.first_seq]
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    east, north = frame.to_local(first.lat_deg, first.lon_deg)
    assert np.hypot(east - start.takeover_m[0], north - start.takeover_m[1]) < 0.05
    assert first.frame == Frame.GLOBAL_INT and first.z == pytest.approx(ALT, abs=1e-3)
    assert all(item.command != 22 for item in new.items)  # no take-off in flight
    assert new.items[-1].command == 21  # lands at the goal, as the old mission did
    if profile == "ardupilot":
        assert new.first_seq == 1 and new.items[0] == HOME_ITEM
    else:
        assert new.first_seq == 0 and new.items[0].current == 1
        assert sum(item.current for item in new.items) == 1


def test_a_vehicle_inside_the_new_zone_is_infeasible() -> None:
    scenario, terrain = flat_scenario()
    new_scenario = changed_scenario(scenario, [Cylinder(810.0, START_Y_M, 100.0)])
    new = plan_from(new_scenario, terrain, start_at(800.0), "ardupilot", HOME_ITEM, None, "land")
    assert not new.feasible and "the vehicle is inside the collision zone" in new.reason


def test_a_vehicle_too_close_to_turn_away_is_infeasible() -> None:
    scenario, terrain = flat_scenario()
    # 30 m ahead at 15 m/s with 4 s to take over: the take-over point is past the threat
    new_scenario = changed_scenario(scenario, [Cylinder(830.0, START_Y_M, 10.0)])
    new = plan_from(new_scenario, terrain, start_at(800.0), "ardupilot", HOME_ITEM, None, "land")
    assert not new.feasible and "too close to turn away" in new.reason


def test_the_flown_mission_maps_into_the_local_frame() -> None:
    scenario, _ = flat_scenario()
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    flown = map_mission(straight_mission("ardupilot"), frame, HOME, flat)
    assert flown.speed_m_s == 15.0 and flown.end == "land"
    assert [p.seq for p in flown.route] == [3, 4]  # the waypoint and the landing point
    goal = flown.route[0].point_m
    assert goal[0] == pytest.approx(3000.0, abs=0.5) and goal[1] == pytest.approx(500.0, abs=1.0)
    assert goal[2] == pytest.approx(ALT)
    px4 = map_mission(straight_mission("px4"), frame, HOME, flat, home_item=False)
    assert [p.seq for p in px4.route] == [2, 3]
    assert threats_of(scenario) == []


def test_a_takeover_point_inside_the_zone_is_too_close_to_turn_away() -> None:
    scenario, terrain = flat_scenario()
    new_scenario = changed_scenario(scenario, [Cylinder(860.0, START_Y_M, 20.0)])
    new = plan_from(new_scenario, terrain, start_at(800.0), "ardupilot", HOME_ITEM, None, "land")
    assert not new.feasible
    assert new.reason.startswith("too close to turn away: the take-over point is inside")
