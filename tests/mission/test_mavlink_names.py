"""Command and frame names: the table matches pymavlink, and readers refuse what it lacks."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.formats import PlanFormatError, WaypointsFormatError, read_plan, write_plan
from mission.formats.waypoints import HEADER, read_waypoints
from mission.items import Command, Frame, MissionItem, command_name, frame_name, has_position
from mission.mavlink_names import COMMAND_NAMES, FRAME_NAMES, POSITION_COMMANDS
from tests.mission.render_mavlink_names import expected_tables


def test_the_table_is_pymavlinks() -> None:
    commands, frames, positioned = expected_tables()
    assert commands == COMMAND_NAMES
    assert frames == FRAME_NAMES
    assert positioned == POSITION_COMMANDS


def test_names_of_the_products_commands_and_frames() -> None:
    assert command_name(Command.NAV_WAYPOINT) == "NAV_WAYPOINT"
    assert command_name(178) == "DO_CHANGE_SPEED"
    assert frame_name(Frame.GLOBAL_RELATIVE_ALT_INT) == "GLOBAL_RELATIVE_ALT_INT"
    assert command_name(9999) == "command 9999" and frame_name(99) == "frame 99"
    assert {member.name for member in Command} <= set(COMMAND_NAMES.values())
    assert {member.name for member in Frame} <= set(FRAME_NAMES.values())


def test_positions_are_checked_only_for_positioned_commands_in_global_frames() -> None:
    assert has_position(Frame.GLOBAL_RELATIVE_ALT_INT, Command.NAV_WAYPOINT)
    assert not has_position(Frame.MISSION, Command.DO_CHANGE_SPEED)
    assert not has_position(1, Command.NAV_WAYPOINT)  # LOCAL_NED: metres, not degrees


positioned_pairs = st.tuples(
    st.sampled_from([0, 3, 5, 6, 10, 11]), st.sampled_from(sorted(POSITION_COMMANDS))
)
off_globe_lat = st.one_of(st.floats(90.0000001, 214.0), st.floats(-214.0, -90.0000001))


@settings(max_examples=60, deadline=None)
@given(positioned_pairs, off_globe_lat, st.integers(0, 3))
def test_any_positioned_row_off_the_globe_is_refused_naming_its_line(
    pair: tuple[int, int], lat_deg: float, blank_lines: int
) -> None:
    frame, command = pair
    home = "0\t1\t0\t16\t0\t0\t0\t0\t-35.0\t149.0\t584\t1\n"
    row = f"1\t0\t{frame}\t{command}\t0\t0\t0\t0\t{lat_deg:.7f}\t149.0\t30\t1\n"
    with pytest.raises(WaypointsFormatError) as exc:
        read_waypoints(HEADER + "\n" + home + "\n" * blank_lines + row)
    assert exc.value.line == 3 + blank_lines
    assert "latitude (x)" in exc.value.reason and "outside -90..90" in exc.value.reason


@settings(max_examples=60, deadline=None)
@given(positioned_pairs, st.floats(180.0000001, 214.0))
def test_any_plan_item_off_the_globe_is_refused_naming_its_field(
    pair: tuple[int, int], lon_deg: float
) -> None:
    frame, command = pair
    home = MissionItem.home(-35.0, 149.0, 584.0)
    item = MissionItem(seq=1, frame=frame, command=command, x=-350_000_000, y=1_490_000_000)
    document = json.loads(write_plan([home, item]))
    document["mission"]["items"][0]["params"][5] = lon_deg
    with pytest.raises(PlanFormatError) as exc:
        read_plan(json.dumps(document))
    assert exc.value.where == "mission.items[0].params[5]"
    assert "outside -180..180" in exc.value.reason


def test_read_back_differences_name_commands_and_frames() -> None:
    from dataclasses import replace

    from mission.link.compare import item_differences

    sent = MissionItem.waypoint(-35.0, 149.0, 30.0, Frame.GLOBAL_RELATIVE_ALT_INT)
    got = replace(sent, command=Command.NAV_LAND, frame=Frame.GLOBAL_TERRAIN_ALT_INT)
    assert item_differences(sent, got) == [
        "frame GLOBAL_RELATIVE_ALT_INT != GLOBAL_TERRAIN_ALT_INT",
        "command NAV_WAYPOINT != NAV_LAND",
    ]


def test_profile_refusals_name_commands_and_frames() -> None:
    from mission.profiles import PROFILES, MissionRuleError

    home = MissionItem.home(-35.0, 149.0, 500.0)
    takeoff = MissionItem.takeoff(-35.0, 149.0, 30.0, Frame.GLOBAL_TERRAIN_ALT_INT).with_seq(1)
    with pytest.raises(MissionRuleError) as exc:
        PROFILES["px4"].check_items([home, takeoff])
    assert "seq 1: frame GLOBAL_TERRAIN_ALT_INT (terrain) is not supported" in str(exc.value)
