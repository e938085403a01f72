"""Autopilot profiles: the defaults each autopilot wants and the missions it refuses.

- `ardupilot`: seq 0 is HOME (the vehicle replaces it with its own home; the mission starts at
  seq 1) and the first item after home must be NAV_TAKEOFF ("Missing Takeoff Cmd" otherwise).
  Flies all three altitude frames; terrain heights come from its own terrain database.
- `px4`: no terrain frame in missions (frames 10/11 get UNSUPPORTED_FRAME): asking for `terrain`
  is an error, unless the caller allows the fallback, in which case the same heights above
  ground are flown as AMSL altitudes (converted with our DEM). DO_CHANGE_SPEED must not be in
  frame 0 or 3. PX4 has no home item: our files still hold home at seq 0 (QGroundControl does the
  same), `wire_items` drops it for upload and `with_home_row` puts one back in front of a
  mission read from the vehicle (what QGroundControl does too).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from mission.formats.qgc_plan import FIRMWARE_ARDUPILOT, FIRMWARE_PX4
from mission.frames import AltFrame, AltitudeFrameError, alt_frame_of, parse_alt_frame
from mission.items import Command, Frame, MissionItem, command_name, frame_name, renumber


class UnknownProfileError(ValueError):
    """The autopilot name is not one of the profiles."""


class MissionRuleError(ValueError):
    """A mission breaks a rule of the autopilot it is for; `problems` lists each one."""

    def __init__(self, profile: str, problems: list[str]) -> None:
        super().__init__(f"{profile} would refuse this mission: " + "; ".join(problems))
        self.profile = profile
        self.problems = problems


_TERRAIN_FRAMES = frozenset({Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})
_ABSOLUTE_FRAMES = frozenset({Frame.GLOBAL, Frame.GLOBAL_INT})
_NAV_FIRST, _NAV_LAST = 16, 95  # the MAV_CMD_NAV_* range
PLACEHOLDER_HOME = MissionItem.home(0.0, 0.0, 0.0)  # a home row when the vehicle gave none


def is_home_row(item: MissionItem) -> bool:
    """True for a mission file's home row: NAV_WAYPOINT in an absolute (AMSL) frame at seq 0."""
    return item.seq == 0 and item.command == Command.NAV_WAYPOINT and item.frame in _ABSOLUTE_FRAMES


@dataclass(frozen=True, slots=True)
class AutopilotProfile:
    name: str
    firmware_type: int  # MAV_AUTOPILOT, as QGroundControl's .plan `firmwareType`
    default_alt_frame: AltFrame
    alt_frames: frozenset[AltFrame]
    home_item_uploaded: bool  # ArduPilot: home is seq 0 of the uploaded list; PX4: no home item
    takeoff_required: bool
    change_speed_refused_frames: frozenset[int] = frozenset()
    nav_in_mission_frame: bool = True  # PX4 takes frame 2 for DO_ commands only

    def resolve_alt_frame(
        self, requested: AltFrame | str | None, terrain_fallback: bool = False
    ) -> AltFrame:
        """The frame to fly: the default for None; AltitudeFrameError if it cannot be flown.

        `terrain_fallback`: when terrain was not asked for explicitly (e.g. a service default),
        an autopilot without the terrain frame flies AMSL altitudes instead.
        """
        if requested is None:
            return self.default_alt_frame
        frame = parse_alt_frame(requested)
        if frame in self.alt_frames:
            return frame
        if frame is AltFrame.TERRAIN and terrain_fallback:
            return AltFrame.AMSL
        flown = ", ".join(sorted(f.value for f in self.alt_frames))
        raise AltitudeFrameError(
            f"alt_frame {frame.value!r} is not supported by {self.name} missions (use {flown})"
        )

    def check_items(self, items: Sequence[MissionItem]) -> None:
        """Raise MissionRuleError if the autopilot would refuse the items (home at seq 0)."""
        problems = self.problems(items)
        if problems:
            raise MissionRuleError(self.name, problems)

    def problems(self, items: Sequence[MissionItem]) -> list[str]:
        """What the autopilot would refuse in the items (home at seq 0); empty when nothing."""
        problems: list[str] = []
        if not items:
            problems.append("the mission is empty (no home item at seq 0)")
        else:
            home = items[0]
            if home.command != Command.NAV_WAYPOINT or home.frame not in _ABSOLUTE_FRAMES:
                problems.append("seq 0 must be the home position (NAV_WAYPOINT, AMSL frame)")
        if self.takeoff_required and (len(items) < 2 or items[1].command != Command.NAV_TAKEOFF):
            problems.append("the first item after home (seq 1) must be NAV_TAKEOFF")
        for seq, item in enumerate(items):
            frame = alt_frame_of(item.frame)
            if frame is not None and frame not in self.alt_frames:
                problems.append(
                    f"seq {seq}: frame {frame_name(item.frame)} ({frame.value}) is not supported"
                )
            if (
                item.command == Command.DO_CHANGE_SPEED
                and item.frame in self.change_speed_refused_frames
            ):
                problems.append(
                    f"seq {seq}: DO_CHANGE_SPEED in frame {frame_name(item.frame)} is refused"
                )
            if (
                not self.nav_in_mission_frame
                and item.frame == Frame.MISSION
                and _NAV_FIRST <= item.command <= _NAV_LAST
            ):
                name = command_name(item.command)
                problems.append(f"seq {seq}: {name} in frame MISSION is refused")
        return problems

    def wire_items(self, items: Sequence[MissionItem]) -> list[MissionItem]:
        """The items of a mission file (home at seq 0) to upload, renumbered: as they are for
        ArduPilot; for PX4 without seq 0 when it is a home row (`is_home_row`)."""
        drop = not self.home_item_uploaded and bool(items) and is_home_row(items[0])
        return renumber(list(items[1:]) if drop else list(items))

    def with_home_row(
        self, items: Sequence[MissionItem], home: MissionItem | None = None
    ) -> list[MissionItem]:
        """A mission read from the vehicle as a mission file (home at seq 0), renumbered: as it
        is for ArduPilot (its seq 0 is its home); for PX4 with `home` (else `PLACEHOLDER_HOME`,
        lat/lon/alt 0 as QGroundControl's) in front."""
        if self.home_item_uploaded:
            return renumber(list(items))
        return renumber([home if home is not None else PLACEHOLDER_HOME, *items])

    def without_terrain_frame(
        self, items: Sequence[MissionItem], ground_amsl_m: Callable[[float, float], float]
    ) -> list[MissionItem]:
        """Terrain-frame items as AMSL items: z + ground(lat_deg, lon_deg) (for PX4 uploads)."""
        converted = []
        for item in items:
            if item.frame in _TERRAIN_FRAMES:
                ground_m = float(ground_amsl_m(item.lat_deg, item.lon_deg))
                item = replace(item, frame=int(Frame.GLOBAL_INT), z=item.z + ground_m)
            converted.append(item)
        return converted


ARDUPILOT = AutopilotProfile(
    name="ardupilot",
    firmware_type=FIRMWARE_ARDUPILOT,
    default_alt_frame=AltFrame.RELATIVE,
    alt_frames=frozenset(AltFrame),
    home_item_uploaded=True,
    takeoff_required=True,
)
PX4 = AutopilotProfile(
    name="px4",
    firmware_type=FIRMWARE_PX4,
    default_alt_frame=AltFrame.RELATIVE,
    alt_frames=frozenset({AltFrame.RELATIVE, AltFrame.AMSL}),
    home_item_uploaded=False,
    takeoff_required=False,
    change_speed_refused_frames=frozenset({Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT}),
    nav_in_mission_frame=False,
)
PROFILES: dict[str, AutopilotProfile] = {ARDUPILOT.name: ARDUPILOT, PX4.name: PX4}


def profile_of_autopilot(mav_autopilot: int | None) -> AutopilotProfile | None:
    """The profile of a heartbeat's `MAV_AUTOPILOT` (3 ArduPilot, 12 PX4); None for others."""
    return next((p for p in PROFILES.values() if p.firmware_type == mav_autopilot), None)


def get_profile(name: str | AutopilotProfile) -> AutopilotProfile:
    """A profile by name ('ardupilot', 'px4'); UnknownProfileError naming the choices."""
    if isinstance(name, AutopilotProfile):
        return name
    profile = PROFILES.get(name.strip().lower())
    if profile is None:
        raise UnknownProfileError(
            f"autopilot {name!r} is not known (choose {', '.join(sorted(PROFILES))})"
        )
    return profile
