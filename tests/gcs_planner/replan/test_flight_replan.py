"""Re-planning a vehicle flying on a real mock over loopback UDP, both profiles: a pop-up
threat on the path ahead is flown around to the goal; one off the remaining path changes
nothing; one that encloses the vehicle is infeasible and the vehicle holds; an upload that
fails leaves the vehicle in hold and the result says so; a PX4 upload that runs late holds the
vehicle at the deadline the plan assumed."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from gcs_planner.replan.conflict import Cylinder
from gcs_planner.replan.replan import replan_vehicle
from mission.link.messages import MissionResult
from mission.link.replace import DEADLINE_HOLD
from mission.mock.server import NO_ANSWER
from tests.gcs_planner.replan.flights import (
    east_of_home_m,
    flying,
    landed,
    min_clearance_m,
    request,
    track_local,
    wait_for,
    x_of_vehicle,
)
from tests.gcs_planner.replan.scenes import GOAL_M, START_Y_M, flat_scenario, waypoint_mission

PROFILES = ["ardupilot", "px4"]
HOLD_MODES = {"BRAKE", "LOITER"}


@pytest.mark.parametrize("profile", PROFILES)
def test_a_popup_threat_ahead_is_flown_around_to_the_goal(profile: str, tmp_path: Path) -> None:
    scenario, terrain = flat_scenario()
    with flying(profile, tmp_path) as flight:
        state = wait_for(flight.link, lambda s: east_of_home_m(s) > 200)
        threat = Cylinder(x_of_vehicle(state) + 800.0, START_Y_M, 150.0)
        before = flight.autopilot.uploads_accepted
        result = replan_vehicle(flight.link, scenario, terrain, request([threat]))
        assert result.outcome == "rerouted", result.reason
        assert flight.autopilot.uploads_accepted == before + 1
        stored = flight.autopilot.mission()
        wait_for(flight.link, landed, timeout_s=40)
    assert result.timeline["active_at"] is not None
    assert result.timeline["requested_at"] <= result.timeline["active_at"]  # type: ignore[operator]
    assert result.from_position["age_s"] < 1.0
    # the current leg enters the threat: both hold before the upload; ArduPilot sets the item
    expected = {"ardupilot": ["hold", "upload+verify", "set_current 1", "resume"],
                "px4": ["hold", "upload+verify", "resume"]}  # fmt: skip
    assert result.procedure == expected[profile]
    if profile == "px4":
        assert stored[0].current == 1  # the first new item is flagged
    track = track_local(flight.track_path, scenario)
    airborne = track[track[:, 2] > 584.5]
    assert min_clearance_m(airborne, [threat], scenario.uav.diameter_m) > 0
    assert np.hypot(track[-1, 0] - GOAL_M[0], track[-1, 1] - GOAL_M[1]) < 5.0  # landed there


@pytest.mark.parametrize("profile", PROFILES)
def test_a_threat_off_the_remaining_path_leaves_the_mission_untouched(
    profile: str, tmp_path: Path
) -> None:
    scenario, terrain = flat_scenario()
    with flying(profile, tmp_path) as flight:
        wait_for(flight.link, lambda s: east_of_home_m(s) > 200)
        before = (flight.autopilot.uploads_accepted, flight.autopilot.mission())
        off_path = Cylinder(1500.0, START_Y_M + 600.0, 200.0)  # beside the leg
        behind = Cylinder(450.0, START_Y_M, 40.0)  # already flown past
        result = replan_vehicle(flight.link, scenario, terrain, request([off_path, behind]))
        state = flight.link.state()
        after = (flight.autopilot.uploads_accepted, flight.autopilot.mission())
    assert result.outcome == "not_needed"
    assert after == before
    assert result.procedure == [] and state.mode in {"AUTO", "MISSION"}


@pytest.mark.parametrize("profile", PROFILES)
def test_a_threat_enclosing_the_vehicle_is_infeasible_and_the_vehicle_holds(
    profile: str, tmp_path: Path
) -> None:
    scenario, terrain = flat_scenario()
    with flying(profile, tmp_path) as flight:
        state = wait_for(flight.link, lambda s: east_of_home_m(s) > 200)
        around = Cylinder(x_of_vehicle(state) + 20.0, START_Y_M, 300.0)
        result = replan_vehicle(flight.link, scenario, terrain, request([around]))
        held = wait_for(flight.link, lambda s: s.mode in HOLD_MODES, timeout_s=5)
        body = flight.autopilot.vehicle.sim.body
        here = (body.lat_deg, body.lon_deg)
        time.sleep(0.3)
        body = flight.autopilot.vehicle.sim.body
        still = (body.lat_deg, body.lon_deg)
    assert result.outcome == "infeasible"
    assert "inside the collision zone" in result.reason
    assert result.policy_applied == "hold" and result.held
    assert held.mode in HOLD_MODES and still == here


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("refusal", [MissionResult.DENIED, NO_ANSWER], ids=["refused", "silent"])
def test_a_failed_upload_leaves_the_vehicle_in_hold_and_says_so(
    profile: str, refusal: int, tmp_path: Path
) -> None:
    scenario, terrain = flat_scenario()
    with flying(profile, tmp_path) as flight:
        state = wait_for(flight.link, lambda s: east_of_home_m(s) > 200)
        with flight.link.mission_client() as client:
            flown = client.download().items
        before = flight.autopilot.mission()
        flight.autopilot.server.reject = refusal
        threat = Cylinder(x_of_vehicle(state) + 800.0, START_Y_M, 150.0)
        result = replan_vehicle(flight.link, scenario, terrain, request([threat]), flown)
        held = wait_for(flight.link, lambda s: s.mode in HOLD_MODES, timeout_s=5)
        time.sleep(0.3)
        after = flight.link.state()
        stored = flight.autopilot.mission()
    assert result.outcome == "failed"
    assert result.held and "upload failed" in result.reason and "left in hold" in result.reason
    assert held.mode in HOLD_MODES and after.mode in HOLD_MODES
    assert result.timeline["active_at"] is None
    assert stored == before  # nothing of the new mission was stored


@pytest.mark.parametrize("profile", PROFILES)
def test_a_vehicle_whose_mission_cannot_be_read_is_held(profile: str, tmp_path: Path) -> None:
    scenario, terrain = flat_scenario()
    with flying(profile, tmp_path) as flight:
        state = wait_for(flight.link, lambda s: east_of_home_m(s) > 200)
        flight.autopilot.server.reject = NO_ANSWER
        threat = Cylinder(x_of_vehicle(state) + 800.0, START_Y_M, 150.0)
        result = replan_vehicle(flight.link, scenario, terrain, request([threat]))
        held = wait_for(flight.link, lambda s: s.mode in HOLD_MODES, timeout_s=5)
    assert result.outcome == "failed" and result.held
    assert "cannot read the vehicle's mission" in result.reason and held.mode in HOLD_MODES


@pytest.mark.parametrize("profile", PROFILES)
def test_a_threat_on_a_later_leg_is_rerouted_and_px4_keeps_flying(
    profile: str, tmp_path: Path
) -> None:
    scenario, terrain = flat_scenario()
    with flying(profile, tmp_path, waypoint_mission(profile, step_m=500.0)) as flight:
        state = wait_for(flight.link, lambda s: east_of_home_m(s) > 150)
        threat = Cylinder(x_of_vehicle(state) + 1200.0, START_Y_M, 120.0)
        result = replan_vehicle(flight.link, scenario, terrain, request([threat]))
        assert result.outcome == "rerouted", result.reason
        wait_for(flight.link, landed, timeout_s=40)
    assert result.conflict is not None and not result.conflict["current_leg"]
    assert result.start is not None and result.start["lead_in_m"] > 0  # turns at speed
    expected = {"ardupilot": ["hold", "upload+verify", "set_current 1", "resume"],
                "px4": ["upload+verify"]}  # fmt: skip
    assert result.procedure == expected[profile]
    track = track_local(flight.track_path, scenario)
    assert min_clearance_m(track[track[:, 2] > 584.5], [threat], scenario.uav.diameter_m) > 0
    assert np.hypot(track[-1, 0] - GOAL_M[0], track[-1, 1] - GOAL_M[1]) < 5.0


@pytest.mark.parametrize("profile", PROFILES)
def test_too_close_to_turn_at_speed_stops_first_and_reroutes(profile: str, tmp_path: Path) -> None:
    scenario, terrain = flat_scenario()
    with flying(profile, tmp_path, waypoint_mission(profile, step_m=100.0)) as flight:
        state = wait_for(flight.link, lambda s: east_of_home_m(s) > 150)
        # the zone starts ~110 m ahead: at 15 m/s the take-over point (10 s ahead) is inside it
        threat = Cylinder(x_of_vehicle(state) + 200.0, START_Y_M, 90.0)
        result = replan_vehicle(flight.link, scenario, terrain, request([threat]))
        assert result.outcome == "rerouted", result.reason
        wait_for(flight.link, landed, timeout_s=40)
    assert result.procedure[0] == "hold"
    assert result.start is not None and result.start["lead_in_m"] == 0  # planned once stopped
    track = track_local(flight.track_path, scenario)
    assert min_clearance_m(track[track[:, 2] > 584.5], [threat], scenario.uav.diameter_m) > 0
    assert np.hypot(track[-1, 0] - GOAL_M[0], track[-1, 1] - GOAL_M[1]) < 5.0


def test_a_late_px4_upload_holds_it_at_the_deadline_and_it_still_gets_around(
    tmp_path: Path,
) -> None:
    scenario, terrain = flat_scenario()
    # 60 ms a round trip: the upload and read-back take far longer than the 0.1 s expected
    with flying("px4", tmp_path, waypoint_mission("px4", step_m=500.0), latency_ms=30.0) as flight:
        state = wait_for(flight.link, lambda s: east_of_home_m(s) > 150)
        threat = Cylinder(x_of_vehicle(state) + 1200.0, START_Y_M, 120.0)
        late = request([threat], expected_planning_s=0.05, expected_upload_s=0.05)
        result = replan_vehicle(flight.link, scenario, terrain, late)
        assert result.outcome == "rerouted", result.reason
        wait_for(flight.link, landed, timeout_s=40)
    assert result.procedure == [DEADLINE_HOLD, "upload+verify", "resume"]
    track = track_local(flight.track_path, scenario)
    assert min_clearance_m(track[track[:, 2] > 584.5], [threat], scenario.uav.diameter_m) > 0
    assert np.hypot(track[-1, 0] - GOAL_M[0], track[-1, 1] - GOAL_M[1]) < 5.0
