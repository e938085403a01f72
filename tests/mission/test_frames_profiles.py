"""Altitude frames and autopilot profiles: defaults, conversions, what each autopilot refuses."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.frames import (
    AltFrame,
    AltitudeFrameError,
    alt_frame_of,
    alt_in_frame,
    alt_to_amsl,
    mav_frame,
    parse_alt_frame,
)
from mission.items import Command, Frame, MissionItem, renumber
from mission.profiles import (
    ARDUPILOT,
    PX4,
    MissionRuleError,
    UnknownProfileError,
    get_profile,
)

heights = st.floats(-500.0, 9000.0)


def test_mav_frames_of_the_three_altitude_frames() -> None:
    assert mav_frame(AltFrame.RELATIVE) == 6
    assert mav_frame(AltFrame.AMSL) == 5
    assert mav_frame(AltFrame.TERRAIN) == 11
    assert [alt_frame_of(f) for f in (0, 3, 10, 2)] == [
        AltFrame.AMSL,
        AltFrame.RELATIVE,
        AltFrame.TERRAIN,
        None,
    ]


def test_parse_alt_frame() -> None:
    assert parse_alt_frame(" Terrain ") is AltFrame.TERRAIN
    with pytest.raises(AltitudeFrameError, match="relative, amsl, terrain"):
        parse_alt_frame("agl")


def test_altitudes_in_each_frame() -> None:
    alt = np.array([650.0, 700.0])
    ground = np.array([580.0, 610.0])
    np.testing.assert_allclose(alt_in_frame(alt, AltFrame.AMSL, 584.0, ground), alt)
    np.testing.assert_allclose(alt_in_frame(alt, AltFrame.RELATIVE, 584.0, ground), [66.0, 116.0])
    np.testing.assert_allclose(alt_in_frame(alt, AltFrame.TERRAIN, 584.0, ground), [70.0, 90.0])


@settings(max_examples=100, deadline=None)
@given(heights, heights, heights, st.sampled_from(list(AltFrame)))
def test_frame_conversion_inverts(alt: float, home: float, ground: float, frame: AltFrame) -> None:
    z = alt_in_frame(alt, frame, home, ground)
    assert float(alt_to_amsl(z, frame, home, ground)) == pytest.approx(alt, abs=1e-9)


def test_profile_defaults_and_lookup() -> None:
    assert get_profile("ArduPilot") is ARDUPILOT
    assert get_profile(PX4) is PX4
    assert (ARDUPILOT.firmware_type, PX4.firmware_type) == (3, 12)
    assert ARDUPILOT.resolve_alt_frame(None) is AltFrame.RELATIVE
    assert PX4.resolve_alt_frame(None) is AltFrame.RELATIVE
    assert ARDUPILOT.resolve_alt_frame("terrain") is AltFrame.TERRAIN
    with pytest.raises(UnknownProfileError, match="ardupilot, px4"):
        get_profile("inav")


def test_px4_refuses_terrain_unless_fallback_is_allowed() -> None:
    with pytest.raises(AltitudeFrameError, match="px4"):
        PX4.resolve_alt_frame("terrain")
    assert PX4.resolve_alt_frame("terrain", terrain_fallback=True) is AltFrame.AMSL
    assert PX4.resolve_alt_frame("amsl") is AltFrame.AMSL


def _mission(frame: int = Frame.GLOBAL_RELATIVE_ALT_INT) -> list[MissionItem]:
    return renumber(
        [
            MissionItem.home(-35.0, 149.0, 580.0),
            MissionItem.takeoff(-35.0, 149.0, 30.0, frame),
            MissionItem.change_speed(10.0),
            MissionItem.waypoint(-35.001, 149.001, 40.0, frame),
            MissionItem.return_to_launch(frame),
        ]
    )


def test_good_missions_pass_both_profiles() -> None:
    assert ARDUPILOT.problems(_mission()) == []
    assert PX4.problems(_mission()) == []
    assert ARDUPILOT.problems(_mission(Frame.GLOBAL_TERRAIN_ALT_INT)) == []
    ARDUPILOT.check_items(_mission())  # and nothing raised
    # The same items with the take-off dropped: ArduPilot's rule names it, PX4 has no such rule.
    no_takeoff = renumber([_mission()[0], *_mission()[2:]])
    assert ARDUPILOT.problems(no_takeoff) == [
        "the first item after home (seq 1) must be NAV_TAKEOFF"
    ]
    assert PX4.problems(no_takeoff) == []


def test_ardupilot_needs_home_then_takeoff() -> None:
    items = _mission()
    with pytest.raises(MissionRuleError, match="NAV_TAKEOFF"):
        ARDUPILOT.check_items(renumber([items[0], *items[2:]]))
    with pytest.raises(MissionRuleError, match="home"):
        ARDUPILOT.check_items(items[1:])
    PX4.check_items(renumber([items[0], *items[2:]]))  # PX4 has no such rule


def test_px4_refusals() -> None:
    with pytest.raises(MissionRuleError) as exc:
        PX4.check_items(_mission(Frame.GLOBAL_TERRAIN_ALT_INT))
    assert len(exc.value.problems) == 3  # takeoff, waypoint, RTL in frame 11
    items = _mission()
    items[2] = replace(items[2], frame=Frame.GLOBAL_RELATIVE_ALT)
    items[4] = MissionItem.return_to_launch().with_seq(4)
    with pytest.raises(MissionRuleError) as exc:
        PX4.check_items(items)
    assert any("DO_CHANGE_SPEED" in p for p in exc.value.problems)
    assert any("NAV_RETURN_TO_LAUNCH in frame MISSION" in p for p in exc.value.problems)
    ARDUPILOT.check_items(items)


def test_wire_items() -> None:
    items = _mission()
    assert ARDUPILOT.wire_items(items) == items
    wire = PX4.wire_items(items)
    assert [item.command for item in wire] == [22, 178, 16, 20]
    assert [item.seq for item in wire] == [0, 1, 2, 3]


def test_terrain_items_converted_to_amsl_for_px4() -> None:
    items = _mission(Frame.GLOBAL_TERRAIN_ALT_INT)
    converted = PX4.without_terrain_frame(items, lambda lat, lon: 500.0 + (lon - 149.0) * 1e4)
    PX4.check_items(converted)
    assert converted[3].frame == Frame.GLOBAL_INT
    assert converted[3].z == pytest.approx(40.0 + 510.0)
    assert converted[2] == items[2]
    assert converted[0].command == Command.NAV_WAYPOINT
