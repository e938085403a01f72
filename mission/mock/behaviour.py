"""How each autopilot flies, names its modes and refuses commands, as data (see the vehicle notes).

- ArduCopter: modes by number (AUTO 3, LOITER 5, RTL 6, LAND 9, BRAKE 17, GUIDED 4); seq 0 is
  home, so a mission starts at seq 1; AUTO from the ground needs a `NAV_TAKEOFF`; refusals answer
  FAILED ("Flight mode change failed", "Arm: ... not landed"); fence breach: FENCE_ACTION 1,
  RTL; the mission is written in place as it arrives; RTL_ALT 15 m; WPNAV_RADIUS 2 m.
- PX4: main/sub modes (AUTO/MISSION, AUTO/LOITER, AUTO/RTL, AUTO/LAND, AUTO/TAKEOFF, POSCTL);
  a mission starts at seq 0 and takes off by itself; refusals answer DENIED or
  TEMPORARILY_REJECTED; fence breach: GF_ACTION 2, hold (AUTO/LOITER); the mission is swapped
  in whole when an upload completes; RTL_RETURN_ALT 60 m; union of inclusion areas.
"""

from __future__ import annotations

from dataclasses import dataclass

from mission.link.messages import MavResult
from mission.link.modes import ARDUCOPTER, PX4, ModeTable
from mission.mock.flight import Activity, FlightConfig


@dataclass(frozen=True, slots=True)
class FlightBehaviour:
    modes: ModeTable
    mode_activity: dict[str, Activity]  # the modes the mock accepts, and what each makes it do
    mission_mode: str
    rtl_mode: str
    land_mode: str
    initial_mode: str
    completed_mode: str | None  # mode after the mission completes in the air (None: unchanged)
    first_seq: int
    takeoff_item_required: bool  # AUTO from the ground needs a NAV_TAKEOFF next
    live_mission: bool  # writes items in place as they arrive (else swaps the whole mission)
    fence_action_mode: str
    union_of_inclusions: bool
    rtl_alt_m: float
    refuse_disarm: MavResult
    refuse_mode: MavResult
    refuse_mission: MavResult  # start without a mission, a seq out of range

    def flight_config(self, cruise_m_s: float) -> FlightConfig:
        return FlightConfig(
            cruise_m_s=cruise_m_s,
            rtl_alt_m=self.rtl_alt_m,
            first_seq=self.first_seq,
            live_mission=self.live_mission,
        )


_ARDUCOPTER_MODES = {
    "AUTO": Activity.MISSION, "LOITER": Activity.IDLE, "BRAKE": Activity.IDLE,
    "GUIDED": Activity.IDLE, "POSHOLD": Activity.IDLE, "ALT_HOLD": Activity.IDLE,
    "STABILIZE": Activity.IDLE, "RTL": Activity.RTL, "LAND": Activity.LAND,
}  # fmt: skip
_PX4_MODES = {
    "MISSION": Activity.MISSION, "LOITER": Activity.IDLE, "POSCTL": Activity.IDLE,
    "ALTCTL": Activity.IDLE, "RTL": Activity.RTL, "LAND": Activity.LAND,
}  # fmt: skip

ARDUPILOT_FLIGHT = FlightBehaviour(
    modes=ARDUCOPTER,
    mode_activity=_ARDUCOPTER_MODES,
    mission_mode="AUTO",
    rtl_mode="RTL",
    land_mode="LAND",
    initial_mode="STABILIZE",
    completed_mode=None,
    first_seq=1,
    takeoff_item_required=True,
    live_mission=True,
    fence_action_mode="RTL",
    union_of_inclusions=False,
    rtl_alt_m=15.0,
    refuse_disarm=MavResult.FAILED,
    refuse_mode=MavResult.FAILED,
    refuse_mission=MavResult.FAILED,
)

PX4_FLIGHT = FlightBehaviour(
    modes=PX4,
    mode_activity=_PX4_MODES,
    mission_mode="MISSION",
    rtl_mode="RTL",
    land_mode="LAND",
    initial_mode="POSCTL",
    completed_mode="LOITER",
    first_seq=0,
    takeoff_item_required=False,
    live_mission=False,
    fence_action_mode="LOITER",
    union_of_inclusions=True,
    rtl_alt_m=60.0,
    refuse_disarm=MavResult.DENIED,
    refuse_mode=MavResult.TEMPORARILY_REJECTED,
    refuse_mission=MavResult.DENIED,
)

FLIGHT_BEHAVIOURS = {"ardupilot": ARDUPILOT_FLIGHT, "px4": PX4_FLIGHT}
