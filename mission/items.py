"""The mission item model: one `MissionItem` mirrors a MAVLink `MISSION_ITEM_INT` message.

Positions are held exactly as the wire carries them: `x`/`y` are int32 degrees * 1e7 and `z` is
metres in the item's altitude frame. Encoding from degrees always rounds (`round()`, never `int()`),
which keeps a point within 5.6 mm of where it was asked for. `param1`-`param4` and `z` are float32
on the wire, so an item holds them as float32 values (rounded to nearest on construction): an item
uploaded and read back compares equal, and files write the shortest text of that float32.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from enum import IntEnum

from mission.mavlink_names import COMMAND_NAMES, FRAME_NAMES, POSITION_COMMANDS

DEG_E7 = 10_000_000
INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1


class Frame(IntEnum):
    """The `MAV_FRAME` values that missions use."""

    GLOBAL = 0  # AMSL altitude, float lat/lon
    MISSION = 2  # not a position: DO_ and condition commands
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11


# Frames whose x/y are a latitude/longitude (WGS84) and z an altitude.
GLOBAL_FRAMES = frozenset(
    {
        Frame.GLOBAL,
        Frame.GLOBAL_RELATIVE_ALT,
        Frame.GLOBAL_INT,
        Frame.GLOBAL_RELATIVE_ALT_INT,
        Frame.GLOBAL_TERRAIN_ALT,
        Frame.GLOBAL_TERRAIN_ALT_INT,
    }
)


def frame_name(frame: int) -> str:
    """`GLOBAL_RELATIVE_ALT_INT` for 6; `frame 99` for a number MAV_FRAME does not define."""
    return FRAME_NAMES.get(int(frame), f"frame {int(frame)}")


def command_name(command: int) -> str:
    """`NAV_WAYPOINT` for 16; `command 9999` for a number MAV_CMD does not define."""
    return COMMAND_NAMES.get(int(command), f"command {int(command)}")


def is_known_frame(frame: int) -> bool:
    return int(frame) in FRAME_NAMES


def is_known_command(command: int) -> bool:
    return int(command) in COMMAND_NAMES


def has_position(frame: int, command: int) -> bool:
    """True when the item's x/y are a WGS84 latitude/longitude (a positioned command in a
    global frame): those must lie in -90..90 / -180..180 degrees."""
    return int(frame) in GLOBAL_FRAMES and int(command) in POSITION_COMMANDS


class Command(IntEnum):
    """The `MAV_CMD` values this product emits (files may hold any other command number)."""

    NAV_WAYPOINT = 16
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_CHANGE_SPEED = 178


class MissionType(IntEnum):
    """`MAV_MISSION_TYPE`: which of the vehicle's lists an item belongs to."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


def deg_to_e7(degrees: float) -> int:
    """Encode degrees as int32 degE7, rounding to the nearest step (1e-7 deg, about 1.1 cm)."""
    value = round(degrees * DEG_E7)
    if not INT32_MIN <= value <= INT32_MAX:
        raise ValueError(f"{degrees} deg does not fit in int32 degE7")
    return value


def e7_to_deg(value: int) -> float:
    return value / DEG_E7


def to_float32(value: float, name: str = "value") -> float:
    """The float32 nearest to `value` (NaN stays NaN); ValueError if it overflows float32."""
    number = float(value)
    if math.isnan(number):
        return math.nan
    try:
        single: float = struct.unpack("<f", struct.pack("<f", number))[0]
    except OverflowError:
        raise ValueError(f"{name} {value} does not fit a float32") from None
    return single


_FLOAT32_FIELDS = ("param1", "param2", "param3", "param4", "z")


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item, field for field as in `MISSION_ITEM_INT` (without the target ids)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0  # latitude, degE7 (or param5 * 1e7 for commands without a position)
    y: int = 0  # longitude, degE7 (or param6 * 1e7)
    z: float = 0.0  # altitude in metres in `frame` (or param7)
    mission_type: int = MissionType.MISSION

    def __post_init__(self) -> None:
        for name in _FLOAT32_FIELDS:
            value = getattr(self, name)
            single = to_float32(value, name)
            if single != value:  # also rewrites NaN payloads to the one NaN
                object.__setattr__(self, name, single)

    @property
    def lat_deg(self) -> float:
        return e7_to_deg(self.x)

    @property
    def lon_deg(self) -> float:
        return e7_to_deg(self.y)

    @property
    def alt_m(self) -> float:
        return self.z

    def with_seq(self, seq: int) -> MissionItem:
        return replace(self, seq=seq)

    # Named constructors for the items this product emits. `seq` is set when a mission is numbered.

    @classmethod
    def home(cls, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> MissionItem:
        """The home row at seq 0 (ArduPilot overwrites it with its own home on read-back).

        Frame 0 (GLOBAL, AMSL), as QGroundControl and Mission Planner write home rows; in a
        `MISSION_ITEM_INT` it is the same absolute frame as 5.
        """
        return cls(
            seq=0,
            frame=Frame.GLOBAL,
            command=Command.NAV_WAYPOINT,
            x=deg_to_e7(lat_deg),
            y=deg_to_e7(lon_deg),
            z=alt_amsl_m,
        )

    @classmethod
    def takeoff(
        cls, lat_deg: float, lon_deg: float, alt_m: float, frame: int, pitch_deg: float = 0.0
    ) -> MissionItem:
        return cls(
            seq=0,
            frame=frame,
            command=Command.NAV_TAKEOFF,
            param1=pitch_deg,
            x=deg_to_e7(lat_deg),
            y=deg_to_e7(lon_deg),
            z=alt_m,
        )

    @classmethod
    def waypoint(
        cls,
        lat_deg: float,
        lon_deg: float,
        alt_m: float,
        frame: int,
        acceptance_radius_m: float = 0.0,
        hold_s: float = 0.0,
    ) -> MissionItem:
        return cls(
            seq=0,
            frame=frame,
            command=Command.NAV_WAYPOINT,
            param1=hold_s,
            param2=acceptance_radius_m,
            x=deg_to_e7(lat_deg),
            y=deg_to_e7(lon_deg),
            z=alt_m,
        )

    @classmethod
    def change_speed(cls, speed_m_s: float, ground_speed: bool = True) -> MissionItem:
        # ArduPilot accepts frame 2 here; PX4 refuses DO_CHANGE_SPEED in frames 0 and 3.
        return cls(
            seq=0,
            frame=Frame.MISSION,
            command=Command.DO_CHANGE_SPEED,
            param1=1.0 if ground_speed else 0.0,
            param2=speed_m_s,
            param3=-1.0,
        )

    @classmethod
    def return_to_launch(cls, frame: int = Frame.MISSION) -> MissionItem:
        """RTL. PX4 refuses NAV commands in frame 2: pass the mission's altitude frame for it."""
        return cls(seq=0, frame=frame, command=Command.NAV_RETURN_TO_LAUNCH)

    @classmethod
    def land(
        cls, lat_deg: float, lon_deg: float, frame: int, ground_alt_m: float = 0.0
    ) -> MissionItem:
        """Land at lat/lon; `ground_alt_m` is the ground there in `frame` (0 above terrain)."""
        return cls(
            seq=0,
            frame=frame,
            command=Command.NAV_LAND,
            x=deg_to_e7(lat_deg),
            y=deg_to_e7(lon_deg),
            z=ground_alt_m,
        )


def renumber(items: list[MissionItem] | tuple[MissionItem, ...]) -> list[MissionItem]:
    """Give items consecutive seq numbers from 0, in order."""
    return [item.with_seq(seq) for seq, item in enumerate(items)]
