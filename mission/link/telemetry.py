"""The vehicle's state as a ground station follows it, kept from the messages the vehicle sends.

`VehicleTracker.update(msg)` takes every message of the link (from any thread) and keeps what
the target system reports in `HEARTBEAT`, `GLOBAL_POSITION_INT`, `MISSION_CURRENT` (with its
extension fields when sent), `MISSION_ITEM_REACHED`, `SYS_STATUS` and `FENCE_STATUS`;
`state()` is a snapshot. Heartbeats count only from the target component (0: any) and not from
components without an autopilot (`MAV_AUTOPILOT_INVALID`: a gimbal, another GCS). The tracker
takes a clock: `connected` means a heartbeat within `HEARTBEAT_TIMEOUT_S` of its time, and
`last_heartbeat_s` is the age of the last heartbeat in seconds (None before the first).
`position_fix()` is a snapshot with the clock time its position arrived, `wait_position(after_s)`
waits for a position newer than that.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mission.link.messages import (
    MAV_MODE_FLAG_SAFETY_ARMED,
    UINT16_MAX,
    FenceStatus,
    GlobalPositionInt,
    Heartbeat,
    MavAutopilot,
    MavType,
    Message,
    MissionCurrent,
    MissionItemReached,
    MissionState,
    SysStatus,
)
from mission.link.modes import mode_name

HEARTBEAT_TIMEOUT_S = 3.0
Clock = Callable[[], float]


@dataclass(frozen=True, slots=True)
class Position:
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float


@dataclass(frozen=True, slots=True)
class Velocity:
    north: float
    east: float
    down: float


@dataclass(frozen=True, slots=True)
class MissionProgress:
    current_seq: int | None = None
    total: int | None = None  # None: the vehicle does not report it
    state: str = "unknown"  # MissionState name, lower case


@dataclass(frozen=True, slots=True)
class Battery:
    voltage_v: float | None = None
    remaining_pct: int | None = None


@dataclass(frozen=True, slots=True)
class FenceState:
    breached: bool = False
    breach_count: int = 0


@dataclass(frozen=True, slots=True)
class VehicleState:
    """What is known of the vehicle; None where it never said."""

    connected: bool = False
    last_heartbeat_s: float | None = None
    autopilot: str | None = None
    vehicle_type: str | None = None
    armed: bool | None = None
    mode: str | None = None
    position: Position | None = None
    velocity_m_s: Velocity | None = None
    heading_deg: float | None = None
    mission: MissionProgress = MissionProgress()
    last_reached_seq: int | None = None
    battery: Battery = Battery()
    fence: FenceState = FenceState()

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _enum_name(enum: type[MavAutopilot] | type[MavType], value: int) -> str:
    try:
        return enum(value).name.lower()
    except ValueError:
        return str(value)


class VehicleTracker:
    """Folds the target's messages into a `VehicleState` (thread-safe)."""

    def __init__(
        self, target_system: int = 1, target_component: int = 1, clock: Clock = time.monotonic
    ) -> None:
        self.target_system = target_system
        self.target_component = target_component
        self.clock = clock
        self._lock = threading.Condition()
        self._state = VehicleState()
        self._heartbeat_at: float | None = None
        self._position_at: float | None = None
        self.autopilot_id: int | None = None
        self.vehicle_type_id: int | None = None

    def update(self, msg: Message) -> None:
        if msg.src_system != self.target_system:
            return
        with self._lock:
            if isinstance(msg, Heartbeat):
                self._on_heartbeat(msg)
            elif isinstance(msg, GlobalPositionInt):
                self._on_position(msg)
            elif isinstance(msg, MissionCurrent):
                self._on_mission_current(msg)
            elif isinstance(msg, MissionItemReached):
                self._replace(last_reached_seq=msg.seq)
            elif isinstance(msg, SysStatus):
                self._on_sys_status(msg)
            elif isinstance(msg, FenceStatus):
                fence = FenceState(breached=msg.breach_status != 0, breach_count=msg.breach_count)
                self._replace(fence=fence)

    def state(self) -> VehicleState:
        with self._lock:
            now = self.clock()
            age_s = None if self._heartbeat_at is None else max(now - self._heartbeat_at, 0.0)
            connected = age_s is not None and age_s <= HEARTBEAT_TIMEOUT_S
            return dataclasses.replace(self._state, connected=connected, last_heartbeat_s=age_s)

    def position_fix(self) -> tuple[VehicleState, float | None]:
        """A snapshot and the clock time its position arrived (None before the first)."""
        with self._lock:
            return self.state(), self._position_at

    def wait_position(self, after_s: float | None, timeout_s: float) -> bool:
        """True once a position arrived after clock time `after_s` (None: any position);
        False after `timeout_s` seconds."""

        def arrived() -> bool:
            at = self._position_at
            return at is not None and (after_s is None or at > after_s)

        with self._lock:
            return self._lock.wait_for(arrived, timeout_s)

    def wait_heartbeat(self, timeout_s: float) -> bool:
        """True once a heartbeat from the target arrived (waits at most `timeout_s` seconds)."""
        with self._lock:
            return self._lock.wait_for(lambda: self._heartbeat_at is not None, timeout_s)

    def _replace(self, **changes: Any) -> None:
        self._state = dataclasses.replace(self._state, **changes)

    def _on_heartbeat(self, msg: Heartbeat) -> None:
        if self.target_component not in (0, msg.src_component):
            return
        if msg.autopilot == MavAutopilot.INVALID:
            return
        self._heartbeat_at = self.clock()
        self.autopilot_id, self.vehicle_type_id = msg.autopilot, msg.type
        self._replace(
            autopilot=_enum_name(MavAutopilot, msg.autopilot),
            vehicle_type=_enum_name(MavType, msg.type),
            armed=bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
            mode=mode_name(msg.autopilot, msg.type, msg.custom_mode),
        )
        self._lock.notify_all()

    def _on_position(self, msg: GlobalPositionInt) -> None:
        self._position_at = self.clock()
        self._lock.notify_all()
        self._replace(
            position=Position(
                lat_deg=msg.lat / 1e7,
                lon_deg=msg.lon / 1e7,
                alt_amsl_m=msg.alt / 1000.0,
                alt_rel_m=msg.relative_alt / 1000.0,
            ),
            velocity_m_s=Velocity(north=msg.vx / 100.0, east=msg.vy / 100.0, down=msg.vz / 100.0),
            heading_deg=None if msg.hdg == UINT16_MAX else msg.hdg / 100.0,
        )

    def _on_mission_current(self, msg: MissionCurrent) -> None:
        total: int | None = msg.total
        if total == UINT16_MAX:
            total = 0
        elif total == 0:
            total = None  # the extension is not supported
        try:
            state = MissionState(msg.mission_state).name.lower()
        except ValueError:
            state = MissionState.UNKNOWN.name.lower()
        self._replace(mission=MissionProgress(current_seq=msg.seq, total=total, state=state))

    def _on_sys_status(self, msg: SysStatus) -> None:
        voltage_v = None if msg.voltage_battery == UINT16_MAX else msg.voltage_battery / 1000.0
        remaining = None if msg.battery_remaining < 0 else msg.battery_remaining
        self._replace(battery=Battery(voltage_v=voltage_v, remaining_pct=remaining))
