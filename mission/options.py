"""Options for turning a planned path into a mission (`MissionOptions`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from mission.frames import AltFrame, AltitudeFrameError
from mission.profiles import AutopilotProfile, UnknownProfileError, get_profile

DEFAULT_MAX_ITEMS = 700  # ArduPilot's capacity on many boards


class MissionOptionsError(ValueError):
    """An option is out of range; `field` names it."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


class EndAction(StrEnum):
    RTL = "rtl"
    LAND = "land"
    NONE = "none"


@dataclass(frozen=True, slots=True)
class MissionOptions:
    """How to build the mission.

    autopilot: 'ardupilot' or 'px4'. alt_frame: 'relative' / 'amsl' / 'terrain', or None for the
    autopilot's default. terrain_fallback: an autopilot without the terrain frame flies AMSL
    instead of refusing (only when terrain was not asked for explicitly). speed_m_s: cruise speed
    (a DO_CHANGE_SPEED item), None for none. acceptance_radius_m: waypoint param2. end: 'rtl',
    'land' (at the goal) or 'none'. tolerance_m: how far the flown polyline may be from the
    smooth path. max_items: the most items (home included) the mission may have.
    terrain_step_m: sampling step of the terrain-following legs that are checked.
    """

    autopilot: str = "ardupilot"
    alt_frame: AltFrame | str | None = None
    speed_m_s: float | None = None
    acceptance_radius_m: float = 2.0
    end: EndAction | str = EndAction.RTL
    tolerance_m: float = 5.0
    max_items: int = DEFAULT_MAX_ITEMS
    terrain_fallback: bool = False
    terrain_step_m: float = 10.0

    def __post_init__(self) -> None:
        try:
            self.profile.resolve_alt_frame(self.alt_frame, self.terrain_fallback)
        except UnknownProfileError as exc:
            raise MissionOptionsError("autopilot", str(exc)) from None
        except AltitudeFrameError as exc:
            raise MissionOptionsError("alt_frame", str(exc)) from None
        self.end_action  # noqa: B018 - validates `end`
        if self.speed_m_s is not None:
            _positive("speed_m_s", self.speed_m_s)
        _positive("tolerance_m", self.tolerance_m)
        _positive("terrain_step_m", self.terrain_step_m)
        if not (math.isfinite(self.acceptance_radius_m) and self.acceptance_radius_m >= 0.0):
            raise MissionOptionsError("acceptance_radius_m", "must be a number >= 0")
        if self.max_items < 4:
            raise MissionOptionsError("max_items", "must be at least 4 (home, takeoff, goal, end)")

    @property
    def profile(self) -> AutopilotProfile:
        return get_profile(self.autopilot)

    @property
    def frame(self) -> AltFrame:
        return self.profile.resolve_alt_frame(self.alt_frame, self.terrain_fallback)

    @property
    def end_action(self) -> EndAction:
        try:
            return EndAction(str(self.end).strip().lower())
        except ValueError:
            choices = ", ".join(action.value for action in EndAction)
            raise MissionOptionsError("end", f"{self.end!r} is not one of {choices}") from None


def _positive(field: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise MissionOptionsError(field, f"must be a number > 0, got {value}")
