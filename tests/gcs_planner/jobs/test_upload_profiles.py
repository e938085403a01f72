"""The service's uploads send a mission's home row as the vehicle's profile wants: the configured
`VehicleConfig.profile` wins (with a warning when the heartbeat disagrees), an unconfigured
vehicle follows its heartbeat; the read-back is compared with what was sent. Real mock
autopilots over loopback UDP."""

from __future__ import annotations

import logging

import pytest

from gcs_planner.core.config import VehicleConfig, parse_vehicle_option
from gcs_planner.jobs.upload_parts import upload_parts
from gcs_planner.jobs.uploads import upload_mission
from mission.formats.waypoints import write_waypoints
from mission.geofence import RallyPoint, rally_items
from mission.items import Command, MissionType
from mission.link.compare import mission_differences
from mission.mock import MockAutopilot
from mission.profiles import PX4
from tests.mission.mock.flying import HOME, mission

TIMEOUT_S = 2.0
ITEMS = mission([(200, 0, 40), (200, 200, 40)], end="land")
TEXT = write_waypoints(ITEMS)


def vehicle(url: str, profile: str | None) -> VehicleConfig:
    return parse_vehicle_option(f"uav={url}" + (f",{profile}" if profile else ""))


@pytest.mark.parametrize("configured", [None, "px4"])
def test_a_px4_vehicle_gets_the_mission_without_the_home_row(configured: str | None) -> None:
    with MockAutopilot("udpin:127.0.0.1:0", profile="px4", home=HOME) as autopilot:
        outcome = upload_mission(vehicle(autopilot.connect_url, configured), TEXT, TIMEOUT_S)
        stored = autopilot.mission()
    assert outcome.verified, outcome
    assert stored[0].command == Command.NAV_TAKEOFF
    assert mission_differences(PX4.wire_items(ITEMS), stored) == []
    assert outcome.items_sent == len(ITEMS) - 1
    assert outcome.readback is not None and outcome.readback["differences"] == []
    assert outcome.readback["items_read"] == len(ITEMS) - 1


@pytest.mark.parametrize("configured", [None, "ardupilot"])
def test_an_ardupilot_vehicle_still_gets_the_home_row_at_seq_0(configured: str | None) -> None:
    with MockAutopilot("udpin:127.0.0.1:0", profile="ardupilot", home=HOME) as autopilot:
        outcome = upload_mission(vehicle(autopilot.connect_url, configured), TEXT, TIMEOUT_S)
        assert autopilot.mission() == ITEMS
    assert outcome.verified and outcome.items_sent == len(ITEMS)
    assert outcome.readback is not None and outcome.readback["skipped_seqs"] == [0]


def test_the_configured_profile_wins_and_a_disagreeing_heartbeat_is_logged(
    caplog: pytest.LogCaptureFixture,
) -> None:
    with (
        caplog.at_level(logging.WARNING, logger="gcs_planner.jobs.upload_parts"),
        MockAutopilot("udpin:127.0.0.1:0", profile="ardupilot", home=HOME) as autopilot,
    ):
        parts = {"mission": TEXT}
        outcome = upload_parts(vehicle(autopilot.connect_url, "px4"), parts, TIMEOUT_S)
        stored = autopilot.mission()
    assert stored[0].command == Command.NAV_TAKEOFF  # sent as configured
    assert outcome.items_sent == len(ITEMS) - 1
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("heartbeat says ardupilot" in w and "px4" in w for w in warnings), warnings


def test_parts_to_px4_drop_the_home_row_of_the_mission_only() -> None:
    rally = rally_items([RallyPoint(HOME[0], HOME[1] + 1e-3, 30.0)])
    parts = {"mission": TEXT, "rally": write_waypoints(rally)}
    with MockAutopilot("udpin:127.0.0.1:0", profile="px4", home=HOME) as autopilot:
        outcome = upload_parts(vehicle(autopilot.connect_url, None), parts, TIMEOUT_S)
        assert autopilot.mission()[0].command == Command.NAV_TAKEOFF
        assert len(autopilot.mission(MissionType.RALLY)) == 1  # the rally point kept
    assert outcome.verified and outcome.readback is not None
    sent = [part["items_sent"] for part in outcome.readback["parts"]]
    assert sent == [len(ITEMS) - 1, 1]
