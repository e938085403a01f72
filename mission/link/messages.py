"""The MAVLink messages of the mission protocol, as small frozen dataclasses of our own.

The protocol code (client, mock autopilot) only ever sees these; `mavlink_adapter` converts them to
and from pymavlink. `src_system`/`src_component` are stamped by the transport on delivery.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from mission.items import MissionItem, MissionType


class MissionResult(IntEnum):
    """`MAV_MISSION_RESULT`: the code a `MISSION_ACK` carries."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


def result_name(code: int) -> str:
    """`MissionResult` name of a code, or the bare number for codes outside the enum."""
    try:
        return MissionResult(code).name
    except ValueError:
        return str(code)


class MavType(IntEnum):
    GENERIC = 0
    FIXED_WING = 1
    QUADROTOR = 2
    GCS = 6


class MavAutopilot(IntEnum):
    GENERIC = 0
    ARDUPILOTMEGA = 3
    INVALID = 8
    PX4 = 12


GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER
AUTOPILOT_COMPONENT_ID = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class Message:
    """Fields every message carries: who sent it (set by the transport)."""

    src_system: int = 0
    src_component: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Targeted(Message):
    """A message addressed to one system/component (0 = broadcast)."""

    target_system: int = 0
    target_component: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Heartbeat(Message):
    type: int = MavType.GCS
    autopilot: int = MavAutopilot.INVALID
    base_mode: int = 0
    custom_mode: int = 0
    system_status: int = 4  # MAV_STATE_ACTIVE


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionCount(Targeted):
    count: int
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionRequestList(Targeted):
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionRequestInt(Targeted):
    seq: int
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionRequest(Targeted):
    """Legacy `MISSION_REQUEST` (asks for a float item; we answer with `MISSION_ITEM_INT`)."""

    seq: int
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionItemInt(Targeted):
    """`MISSION_ITEM_INT`; `legacy_float` marks one that arrived as a float `MISSION_ITEM`."""

    item: MissionItem
    legacy_float: bool = False

    @property
    def seq(self) -> int:
        return self.item.seq

    @property
    def mission_type(self) -> int:
        return self.item.mission_type


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionAck(Targeted):
    result: int
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionClearAll(Targeted):
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionSetCurrent(Targeted):
    seq: int


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionCurrent(Message):
    """`seq`; extensions: `total` (0 not supported, UINT16_MAX no mission), `mission_state`
    (`MissionState`), `mission_mode` (0 unknown, 1 in mission mode, 2 suspended)."""

    seq: int
    total: int = 0
    mission_state: int = 0
    mission_mode: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionWritePartialList(Targeted):
    start_index: int
    end_index: int
    mission_type: int = MissionType.MISSION


MISSION_REQUESTS = (MissionRequestInt, MissionRequest)


# -- vehicle operations: telemetry and commands -------------------------------------------

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128
UINT16_MAX = 65535


class MissionState(IntEnum):
    """`MISSION_STATE`, the `mission_state` extension of `MISSION_CURRENT`."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


class MavResult(IntEnum):
    """`MAV_RESULT`: the code a `COMMAND_ACK` carries."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6


def mav_result_name(code: int) -> str:
    """`MavResult` name of a code, or the bare number for codes outside the enum."""
    try:
        return MavResult(code).name
    except ValueError:
        return str(code)


@dataclass(frozen=True, slots=True, kw_only=True)
class GlobalPositionInt(Message):
    """`GLOBAL_POSITION_INT`: degE7, mm (AMSL and above home), cm/s (NED), cdeg (65535 unknown)."""

    time_boot_ms: int = 0
    lat: int = 0
    lon: int = 0
    alt: int = 0
    relative_alt: int = 0
    vx: int = 0
    vy: int = 0
    vz: int = 0
    hdg: int = UINT16_MAX


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionItemReached(Message):
    seq: int


@dataclass(frozen=True, slots=True, kw_only=True)
class SysStatus(Message):
    """`SYS_STATUS`, the battery part: mV (UINT16_MAX unknown), percent (-1 unknown)."""

    voltage_battery: int = UINT16_MAX
    battery_remaining: int = -1


@dataclass(frozen=True, slots=True, kw_only=True)
class FenceStatus(Message):
    """`FENCE_STATUS`: breach_type 0 none, 1 min altitude, 2 max altitude, 3 boundary."""

    breach_status: int = 0
    breach_count: int = 0
    breach_type: int = 0
    breach_time: int = 0  # ms since boot of the last breach


@dataclass(frozen=True, slots=True, kw_only=True)
class CommandLong(Targeted):
    command: int
    confirmation: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    param5: float = 0.0
    param6: float = 0.0
    param7: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class CommandAck(Targeted):
    """`COMMAND_ACK`; `progress` is meaningful with IN_PROGRESS (0-100, 255 unknown)."""

    command: int
    result: int
    progress: int = 0
    result_param2: int = 0
