"""What the mock vehicle publishes, and when (wall-clock rates, so a speed-up never floods a link).

`HEARTBEAT` 1 Hz (sent by the autopilot loop), `GLOBAL_POSITION_INT` 10 Hz, `SYS_STATUS` and
`FENCE_STATUS` 1 Hz, `MISSION_CURRENT` 1 Hz and on change, `MISSION_ITEM_REACHED` on the event.
The rates are in wall time whatever the speed-up: at speed-up 50 a position report is 5 simulated
seconds apart, but the link carries what a real vehicle's would.
"""

from __future__ import annotations

from dataclasses import dataclass

from mission.items import deg_to_e7
from mission.link.messages import FenceStatus, GlobalPositionInt, SysStatus
from mission.mock.kinematics import Body

POSITION_PERIOD_S = 0.1
STATUS_PERIOD_S = 1.0
FULL_BATTERY_V = 16.8  # 4S LiPo
EMPTY_BATTERY_V = 12.8
FENCE_BREACH_BOUNDARY = 3


def position_message(body: Body, home_alt_m: float, time_boot_ms: int) -> GlobalPositionInt:
    return GlobalPositionInt(
        time_boot_ms=time_boot_ms,
        lat=deg_to_e7(body.lat_deg),
        lon=deg_to_e7(body.lon_deg),
        alt=round(body.alt_amsl_m * 1000.0),
        relative_alt=round((body.alt_amsl_m - home_alt_m) * 1000.0),
        vx=round(body.north_m_s * 100.0),
        vy=round(body.east_m_s * 100.0),
        vz=round(body.down_m_s * 100.0),
        hdg=round(body.heading_deg * 100.0) % 36000,
    )


def battery_message(remaining_pct: float) -> SysStatus:
    pct = min(max(remaining_pct, 0.0), 100.0)
    volts = EMPTY_BATTERY_V + (FULL_BATTERY_V - EMPTY_BATTERY_V) * pct / 100.0
    return SysStatus(voltage_battery=round(volts * 1000.0), battery_remaining=round(pct))


def fence_message(breached: bool, breach_count: int, breach_time_ms: int) -> FenceStatus:
    return FenceStatus(
        breach_status=int(breached),
        breach_count=breach_count,
        breach_type=FENCE_BREACH_BOUNDARY if breach_count else 0,
        breach_time=breach_time_ms,
    )


@dataclass
class Schedule:
    """When each periodic message is next due (wall-clock seconds)."""

    next_position_s: float
    next_status_s: float

    def due(self, now: float) -> tuple[bool, bool]:
        """(position due, status due), and books the next times."""
        position = now >= self.next_position_s
        status = now >= self.next_status_s
        if position:
            self.next_position_s = max(self.next_position_s + POSITION_PERIOD_S, now)
        if status:
            self.next_status_s = max(self.next_status_s + STATUS_PERIOD_S, now)
        return position, status

    def next_due_s(self) -> float:
        return min(self.next_position_s, self.next_status_s)
