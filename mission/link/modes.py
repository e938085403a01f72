"""Flight mode names and numbers of each autopilot (the `custom_mode` of `HEARTBEAT`).

- ArduPilot: `custom_mode` is the mode number of the vehicle's firmware (ArduCopter for
  multirotors, ArduPlane for fixed wings), e.g. ArduCopter 3 AUTO, 5 LOITER, 6 RTL, 17 BRAKE.
- PX4: main mode in byte 2 and sub mode in byte 3 of `custom_mode`; `DO_SET_MODE` takes them as
  param2 and param3. Names follow pymavlink's (`MISSION` is AUTO/MISSION, `LOITER` AUTO/LOITER).
Unknown numbers get a name that shows them (`MODE_42`, `PX4_4_9`), never an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.link.messages import MavAutopilot, MavType

_ARDUCOPTER = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
    7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE",
    16: "POSHOLD", 17: "BRAKE", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS",
    21: "SMART_RTL", 22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID",
    26: "AUTOROTATE", 27: "AUTO_RTL",
}  # fmt: skip
_ARDUPLANE = {
    0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA", 6: "FBWB",
    7: "CRUISE", 8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER", 13: "TAKEOFF",
    14: "AVOID_ADSB", 15: "GUIDED", 17: "QSTABILIZE", 18: "QHOVER", 19: "QLOITER",
    20: "QLAND", 21: "QRTL", 22: "QAUTOTUNE", 23: "QACRO", 24: "THERMAL", 25: "LOITER_ALT_QLAND",
}  # fmt: skip
_PX4_AUTO = 4
_PX4 = {
    (1, 0): "MANUAL", (2, 0): "ALTCTL", (3, 0): "POSCTL", (5, 0): "ACRO", (6, 0): "OFFBOARD",
    (7, 0): "STABILIZED", (8, 0): "RATTITUDE", (_PX4_AUTO, 1): "READY",
    (_PX4_AUTO, 2): "TAKEOFF", (_PX4_AUTO, 3): "LOITER", (_PX4_AUTO, 4): "MISSION",
    (_PX4_AUTO, 5): "RTL", (_PX4_AUTO, 6): "LAND", (_PX4_AUTO, 7): "RTGS",
    (_PX4_AUTO, 8): "FOLLOWME", (_PX4_AUTO, 9): "PRECLAND",
}  # fmt: skip
_FIXED_WING_TYPES = frozenset({MavType.FIXED_WING})


def _byte(value: float) -> int | None:
    return int(value) if math.isfinite(value) and 0 <= value < 256 else None


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """PX4's `custom_mode`: main mode in byte 2, sub mode in byte 3."""
    return (main_mode << 16) | (sub_mode << 24)


def px4_main_sub(custom_mode: int) -> tuple[int, int]:
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


@dataclass(frozen=True, slots=True)
class ModeTable:
    """The modes of one autopilot family: names from numbers and the `DO_SET_MODE` params."""

    family: str
    _names: dict[int, str]  # custom_mode -> name

    def name(self, custom_mode: int) -> str:
        known = self._names.get(custom_mode)
        if known is not None:
            return known
        if self.family == "px4":
            main, sub = px4_main_sub(custom_mode)
            return f"PX4_{main}_{sub}"
        return f"MODE_{custom_mode}"

    def number(self, name: str) -> int:
        """The `custom_mode` of a mode name; KeyError naming the choices when unknown."""
        for number, known in self._names.items():
            if known == name.upper():
                return number
        raise KeyError(f"{self.family} has no mode {name!r} (modes: {', '.join(self.names)})")

    @property
    def names(self) -> list[str]:
        return list(self._names.values())

    def set_mode_params(self, name: str) -> tuple[float, float]:
        """`DO_SET_MODE` (param2, param3) for a mode: PX4 main/sub, ArduPilot (number, 0)."""
        number = self.number(name)
        if self.family == "px4":
            main, sub = px4_main_sub(number)
            return float(main), float(sub)
        return float(number), 0.0

    def from_set_mode_params(self, param2: float, param3: float) -> int:
        """The `custom_mode` a `DO_SET_MODE` asks for (its param2 and param3); -1 for params
        that are no mode number (NaN, out of range)."""
        main, sub = _byte(param2), _byte(param3)
        if main is None or (self.family == "px4" and sub is None):
            return -1
        return px4_custom_mode(main, sub or 0) if self.family == "px4" else main


ARDUCOPTER = ModeTable("arducopter", _ARDUCOPTER)
ARDUPLANE = ModeTable("arduplane", _ARDUPLANE)
PX4 = ModeTable("px4", {px4_custom_mode(main, sub): name for (main, sub), name in _PX4.items()})


def mode_table(autopilot: int | None, vehicle_type: int | None = None) -> ModeTable | None:
    """The mode table for a heartbeat's autopilot and type; None for autopilots we do not know."""
    if autopilot == MavAutopilot.PX4:
        return PX4
    if autopilot == MavAutopilot.ARDUPILOTMEGA:
        return ARDUPLANE if vehicle_type in _FIXED_WING_TYPES else ARDUCOPTER
    return None


def mode_name(autopilot: int | None, vehicle_type: int | None, custom_mode: int) -> str:
    """The mode's name for this autopilot (`MODE_n` for an autopilot without a table)."""
    table = mode_table(autopilot, vehicle_type)
    return table.name(custom_mode) if table is not None else f"MODE_{custom_mode}"
