"""MAVLink encoding of the vehicle-operation messages (telemetry, commands).

Called by `mavlink_adapter` with its pymavlink objects (duck-typed here, so this module does not
import pymavlink): both return None for messages they do not cover,
and the adapter handles those itself.
"""

from __future__ import annotations

from typing import Any

from mission.link.messages import (
    CommandAck,
    CommandLong,
    FenceStatus,
    GlobalPositionInt,
    Message,
    MissionCurrent,
    MissionItemReached,
    SysStatus,
)

_UINT32 = 2**32


def encode(mav: Any, msg: Message) -> Any | None:
    """The pymavlink message for `msg`, or None when `msg` is not a vehicle-operation message."""
    if isinstance(msg, GlobalPositionInt):
        return mav.global_position_int_encode(
            msg.time_boot_ms % _UINT32, msg.lat, msg.lon, msg.alt, msg.relative_alt,
            msg.vx, msg.vy, msg.vz, msg.hdg,
        )  # fmt: skip
    if isinstance(msg, MissionCurrent):
        return mav.mission_current_encode(msg.seq, msg.total, msg.mission_state, msg.mission_mode)
    if isinstance(msg, MissionItemReached):
        return mav.mission_item_reached_encode(msg.seq)
    if isinstance(msg, SysStatus):
        return mav.sys_status_encode(0, 0, 0, 0, msg.voltage_battery, -1, msg.battery_remaining,
                                     0, 0, 0, 0, 0, 0)  # fmt: skip
    if isinstance(msg, FenceStatus):
        return mav.fence_status_encode(
            msg.breach_status, msg.breach_count, msg.breach_type, msg.breach_time % _UINT32
        )
    if isinstance(msg, CommandLong):
        return mav.command_long_encode(
            msg.target_system, msg.target_component, msg.command, msg.confirmation,
            msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7,
        )  # fmt: skip
    if isinstance(msg, CommandAck):
        return mav.command_ack_encode(
            msg.command, msg.result, msg.progress, msg.result_param2,
            msg.target_system, msg.target_component,
        )  # fmt: skip
    return None


def decode(m: Any, src: dict[str, int]) -> Message | None:
    """Our dataclass for pymavlink message `m`, or None when `m` is not covered here."""
    kind = m.get_type()
    if kind == "GLOBAL_POSITION_INT":
        return GlobalPositionInt(
            time_boot_ms=m.time_boot_ms, lat=m.lat, lon=m.lon, alt=m.alt,
            relative_alt=m.relative_alt, vx=m.vx, vy=m.vy, vz=m.vz, hdg=m.hdg, **src,
        )  # fmt: skip
    if kind == "MISSION_CURRENT":
        return MissionCurrent(
            seq=m.seq,
            total=getattr(m, "total", 0),
            mission_state=getattr(m, "mission_state", 0),
            mission_mode=getattr(m, "mission_mode", 0),
            **src,
        )
    if kind == "MISSION_ITEM_REACHED":
        return MissionItemReached(seq=m.seq, **src)
    if kind == "SYS_STATUS":
        return SysStatus(
            voltage_battery=m.voltage_battery, battery_remaining=m.battery_remaining, **src
        )
    if kind == "FENCE_STATUS":
        return FenceStatus(
            breach_status=m.breach_status, breach_count=m.breach_count,
            breach_type=m.breach_type, breach_time=m.breach_time, **src,
        )  # fmt: skip
    if kind == "COMMAND_LONG":
        return CommandLong(
            target_system=m.target_system, target_component=m.target_component,
            command=m.command, confirmation=m.confirmation, param1=m.param1, param2=m.param2,
            param3=m.param3, param4=m.param4, param5=m.param5, param6=m.param6,
            param7=m.param7, **src,
        )  # fmt: skip
    if kind == "COMMAND_ACK":
        return CommandAck(
            target_system=getattr(m, "target_system", 0),
            target_component=getattr(m, "target_component", 0),
            command=m.command, result=m.result, progress=getattr(m, "progress", 0),
            result_param2=getattr(m, "result_param2", 0), **src,
        )  # fmt: skip
    return None
