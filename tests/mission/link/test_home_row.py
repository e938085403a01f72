"""A mission file's home row (seq 0) on upload: ArduPilot gets it as seq 0, PX4 (no home item)
gets the mission without it, as its heartbeat (or the caller's profile) says; the read-back is
compared with what was sent, and a PX4 download gets a home row back in front. The flying PX4
mock shows why: it flies seq 0 like any item, so a home row sent to it is a waypoint at ground
level at home before the take-off."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.items import Command, Frame, MissionItem
from mission.link import MissionClient, connect, memory_pair
from mission.link.compare import mission_differences
from mission.link.vehicle_link import open_vehicle_link
from mission.mock import MockAutopilot
from mission.mock.track import read_track
from mission.profiles import ARDUPILOT, PLACEHOLDER_HOME, PX4, is_home_row, profile_of_autopilot
from tests.mission.mock.flying import HOME, REL, mission

SPEEDUP = 100.0
TAKEOFF_M = 30.0
LEGS = [(300, 0, 40), (300, 300, 40)]


def file_mission() -> list[MissionItem]:
    """As the builder writes it: home row at ground level, take-off, waypoints, land."""
    items = mission(LEGS, end="land", takeoff_m=TAKEOFF_M)
    assert is_home_row(items[0]) and items[1].command == Command.NAV_TAKEOFF
    return items


def first_leg_altitude_m(track: Path) -> float:
    """Height above home when the vehicle moved on from seq 0 to seq 1."""
    samples = read_track(track)
    at_seq1 = next(s for s in samples if s.current_seq == 1)
    return at_seq1.alt_amsl_m - HOME[2]


def fly_first_item(items: list[MissionItem], home_row: bool, track: Path) -> list[MissionItem]:
    """Upload `items` to a flying PX4 mock, arm, start, until it flies seq 1; what it stores."""
    with (
        MockAutopilot(
            "udpin:127.0.0.1:0", profile="px4", home=HOME, speedup=SPEEDUP, track_path=track
        ) as autopilot,
        open_vehicle_link(autopilot.connect_url) as link,
    ):
        with link.mission_client() as client:
            assert client.upload(items, home_row=home_row).verified
        commander = link.commander()
        try:
            assert commander.arm().result_name == "ACCEPTED"
            assert commander.start().result_name == "ACCEPTED"
            deadline = time.monotonic() + 20.0
            while (link.state().mission.current_seq or 0) < 2:
                assert time.monotonic() < deadline, link.state()
                time.sleep(0.05)
        finally:
            commander.close()
        return autopilot.mission()


def test_px4_flies_a_home_row_sent_to_it_as_a_ground_level_waypoint(tmp_path: Path) -> None:
    # The bug: the file as it is, home row included. PX4 stores it as seq 0 and flies it:
    # it reaches "home" near the ground before its take-off item starts.
    stored = fly_first_item(file_mission(), home_row=False, track=tmp_path / "bug.csv")
    assert is_home_row(stored[0])
    assert first_leg_altitude_m(tmp_path / "bug.csv") < 5.0


def test_px4_gets_the_mission_without_the_home_row_and_takes_off_first(tmp_path: Path) -> None:
    items = file_mission()
    stored = fly_first_item(items, home_row=True, track=tmp_path / "fixed.csv")
    assert stored[0].command == Command.NAV_TAKEOFF
    assert mission_differences(PX4.wire_items(items), stored) == []
    assert first_leg_altitude_m(tmp_path / "fixed.csv") >= TAKEOFF_M - 1.0


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_the_heartbeat_decides_and_the_read_back_is_compared_with_what_was_sent(
    profile: str,
) -> None:
    items = file_mission()
    with (
        MockAutopilot("udpin:127.0.0.1:0", profile=profile, home=HOME) as autopilot,
        connect(autopilot.connect_url) as client,
    ):
        result = client.upload(items, home_row=True)
        stored = autopilot.mission()
        back = client.download(home_row=True)
    assert result.verified
    if profile == "ardupilot":
        assert not result.home_row_dropped and result.items_sent == len(items)
        assert stored == items and result.skipped_seqs == (0,)
        assert back.items[0] == MissionItem.home(*HOME)  # ArduPilot's own home at seq 0
    else:
        assert result.home_row_dropped and result.items_sent == len(items) - 1
        assert stored[0].command == Command.NAV_TAKEOFF and result.skipped_seqs == ()
        assert back.items[0] == PLACEHOLDER_HOME and is_home_row(back.items[0])
    assert mission_differences(result.sent, result.read_back, frozenset(result.skipped_seqs)) == []
    assert mission_differences(items, back.items, frozenset({0})) == []


def test_a_configured_profile_wins_over_the_heartbeat_and_is_reported() -> None:
    items = file_mission()
    with (
        MockAutopilot("udpin:127.0.0.1:0", profile="ardupilot", home=HOME) as autopilot,
        connect(autopilot.connect_url) as client,
    ):
        assert client.profile_mismatch("ardupilot") is None
        assert client.profile_mismatch(None) is None
        warning = client.profile_mismatch("px4")
        assert warning is not None and "ardupilot" in warning and "px4" in warning
        result = client.upload(items, home_row=True, profile="px4")
    assert result.home_row_dropped and autopilot.mission()[0].command == Command.NAV_TAKEOFF


def test_without_home_row_and_for_other_lists_the_items_go_as_they_are() -> None:
    items = file_mission()
    with (
        MockAutopilot("udpin:127.0.0.1:0", profile="px4", home=HOME) as autopilot,
        connect(autopilot.connect_url) as client,
    ):
        assert client.upload(items).items_sent == len(items)  # what replace_mission relies on
        assert autopilot.mission() == items
        assert mission_differences(items, client.download().items) == []  # the raw list


def test_the_heartbeat_autopilot_names_the_profile() -> None:
    assert profile_of_autopilot(3) is ARDUPILOT and profile_of_autopilot(12) is PX4
    assert profile_of_autopilot(0) is None and profile_of_autopilot(None) is None  # MAVSDK


def test_an_autopilot_without_a_profile_gets_the_home_row() -> None:
    client_end, vehicle_end = memory_pair()
    client = MissionClient(client_end)
    client.session.autopilot = 0  # MAV_AUTOPILOT_GENERIC, e.g. MAVSDK's MissionRawServer
    assert client.mission_profile() is None
    assert client.mission_profile("px4") is PX4
    client.close()
    vehicle_end.close()


positions = st.tuples(st.floats(-80, 80), st.floats(-179, 179), st.floats(-100, 5000)).map(
    lambda p: MissionItem.home(*p)
)
waypoints = st.lists(
    st.tuples(st.floats(-80, 80), st.floats(-179, 179), st.floats(0, 500)).map(
        lambda p: MissionItem.waypoint(*p, REL)
    ),
    max_size=8,
)


@given(positions, waypoints)
def test_wire_items_and_with_home_row_are_inverse_for_px4(
    home: MissionItem, rest: list[MissionItem]
) -> None:
    takeoff = MissionItem.takeoff(home.lat_deg, home.lon_deg, TAKEOFF_M, REL)
    file_items = [item.with_seq(seq) for seq, item in enumerate([home, takeoff, *rest])]
    wire = PX4.wire_items(file_items)
    assert wire[0].command == Command.NAV_TAKEOFF and len(wire) == len(file_items) - 1
    assert [item.seq for item in wire] == list(range(len(wire)))
    assert PX4.with_home_row(wire, home) == file_items
    assert PX4.wire_items(wire) == wire  # a mission without a home row loses nothing
    assert ARDUPILOT.wire_items(file_items) == file_items
    assert ARDUPILOT.with_home_row(file_items) == file_items


def test_a_first_item_in_a_relative_frame_is_not_a_home_row() -> None:
    first = MissionItem.waypoint(*HOME[:2], 30.0, Frame.GLOBAL_RELATIVE_ALT)
    assert not is_home_row(first.with_seq(0))
    assert not is_home_row(MissionItem.home(*HOME).with_seq(1))
