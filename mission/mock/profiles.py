"""How a real autopilot behaves in the mission protocol, as data (see the protocol notes).

Timers are the firmware's own: ArduPilot re-requests after 1 s and cancels an upload after 8 s
without an item; PX4 re-requests every 250 ms and gives up silently after 5 s.
"""

from __future__ import annotations

from dataclasses import dataclass

from mission.items import Frame
from mission.link.messages import MavAutopilot, MissionResult

DO_CHANGE_SPEED = 178
DO_JUMP = 177
_POSITION_FRAMES = frozenset(
    {Frame.GLOBAL, Frame.GLOBAL_RELATIVE_ALT, Frame.GLOBAL_INT, Frame.GLOBAL_RELATIVE_ALT_INT}
)
_TERRAIN_FRAMES = frozenset({Frame.GLOBAL_TERRAIN_ALT, Frame.GLOBAL_TERRAIN_ALT_INT})
_NAV_COMMANDS_WITHOUT_POSITION = frozenset({20, 93})  # RETURN_TO_LAUNCH, NAV_DELAY


@dataclass(frozen=True, slots=True)
class Profile:
    name: str
    autopilot: int
    rerequest_s: float  # re-send the pending MISSION_REQUEST after this long
    give_up_s: float  # abandon an upload after this long without an accepted item
    cancel_ack: bool  # send MISSION_ACK(OPERATION_CANCELLED) when giving up (else silent)
    legacy_requests: bool  # upload requests are MISSION_REQUEST (not _INT)
    home_at_seq0: bool  # reading seq 0 of the mission returns the vehicle's home
    atomic_upload: bool  # a failed upload leaves the old mission (else a partial one)
    ack_wrong_seq: bool  # an unexpected item gets INVALID_SEQUENCE (else silently ignored)
    partial_write: bool  # supports MISSION_WRITE_PARTIAL_LIST
    strict_download: bool  # download requests must be for seq n or n-1, else ERROR
    int_frames_on_read: bool  # items read with _INT come back in the _INT frame twin
    busy_ignores_control: bool  # CLEAR_ALL / SET_CURRENT ignored during a transfer
    reack_last_item: bool  # a repeated last item after completion is ACKed again
    count_restarts_at_seq0: bool  # repeated COUNT before the first item re-sends request 0
    px4_item_rules: bool  # no terrain frames; DO_CHANGE_SPEED not in position frames

    def check_item(self, frame: int, command: int) -> MissionResult:
        """ACCEPTED, or the code this firmware refuses the item with."""
        if not self.px4_item_rules:
            return MissionResult.ACCEPTED
        if frame in _TERRAIN_FRAMES:
            return MissionResult.UNSUPPORTED_FRAME
        if frame == Frame.MISSION:
            is_nav = command < 100 and command not in _NAV_COMMANDS_WITHOUT_POSITION
            return MissionResult.UNSUPPORTED_FRAME if is_nav else MissionResult.ACCEPTED
        if frame not in _POSITION_FRAMES:
            return MissionResult.UNSUPPORTED_FRAME
        if command == DO_CHANGE_SPEED:
            return MissionResult.UNSUPPORTED
        return MissionResult.ACCEPTED


ARDUPILOT = Profile(
    name="ardupilot",
    autopilot=MavAutopilot.ARDUPILOTMEGA,
    rerequest_s=1.0,
    give_up_s=8.0,
    cancel_ack=True,
    legacy_requests=True,
    home_at_seq0=True,
    atomic_upload=False,
    ack_wrong_seq=True,
    partial_write=True,
    strict_download=False,
    int_frames_on_read=False,
    busy_ignores_control=False,
    reack_last_item=False,
    count_restarts_at_seq0=False,
    px4_item_rules=False,
)

PX4 = Profile(
    name="px4",
    autopilot=MavAutopilot.PX4,
    rerequest_s=0.25,
    give_up_s=5.0,
    cancel_ack=False,
    legacy_requests=False,
    home_at_seq0=False,
    atomic_upload=True,
    ack_wrong_seq=False,
    partial_write=False,
    strict_download=True,
    int_frames_on_read=True,
    busy_ignores_control=True,
    reack_last_item=True,
    count_restarts_at_seq0=True,
    px4_item_rules=True,
)

PROFILES = {p.name: p for p in (ARDUPILOT, PX4)}


def profile_named(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        known = ", ".join(sorted(PROFILES))
        raise ValueError(f"profile must be one of {known}, got {name!r}") from None
