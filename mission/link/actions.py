"""The operator's commands, each as the MAVLink command its autopilot wants.

| action | MAVLink |
|---|---|
| arm / disarm | `COMPONENT_ARM_DISARM` (400), param1 1 / 0 |
| start | `MISSION_START` (300) |
| hold | `DO_SET_MODE` (176): ArduCopter BRAKE (LOITER if BRAKE is refused), ArduPlane LOITER, PX4 AUTO/LOITER |
| resume | `DO_SET_MODE`: ArduPilot AUTO, PX4 AUTO/MISSION (the mission goes on from its current item) |
| rtl / land | `NAV_RETURN_TO_LAUNCH` (20) / `NAV_LAND` (21) |
| set_current N | `DO_SET_MISSION_CURRENT` (224); the legacy `MISSION_SET_CURRENT` message only when the vehicle answers UNSUPPORTED |
"""  # noqa: E501

from __future__ import annotations

from collections.abc import Callable

from mission.link.commands import (
    CommandOutcome,
    CommandRejectedError,
    CommandUnsupportedError,
    Params,
    send_command,
)
from mission.link.download import set_current_item
from mission.link.messages import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MavResult
from mission.link.modes import ModeTable, mode_table
from mission.link.results import RetryPolicy
from mission.link.session import Session

ARM_DISARM = 400
DO_SET_MODE = 176
MISSION_START = 300
DO_SET_MISSION_CURRENT = 224
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
ACTIONS = ("arm", "disarm", "start", "hold", "resume", "rtl", "land", "set_current")
_HOLD_MODES = {"arducopter": ("BRAKE", "LOITER"), "arduplane": ("LOITER",), "px4": ("LOITER",)}
_MISSION_MODES = {"arducopter": "AUTO", "arduplane": "AUTO", "px4": "MISSION"}
_FALLBACK_RESULTS = frozenset({MavResult.DENIED, MavResult.UNSUPPORTED, MavResult.FAILED})
VehicleKind = Callable[[], tuple[int | None, int | None]]  # (MAV_AUTOPILOT, MAV_TYPE)


def _params(*values: float) -> Params:
    padded = (*values, *([0.0] * (7 - len(values))))
    return (padded[0], padded[1], padded[2], padded[3], padded[4], padded[5], padded[6])


class VehicleCommander:
    """Runs the actions above on one vehicle over a `Session` (every wait bounded)."""

    def __init__(
        self, session: Session, policy: RetryPolicy | None = None, kind: VehicleKind | None = None
    ) -> None:
        self.session = session
        self.policy = policy or RetryPolicy()
        self._kind = kind or (lambda: (session.autopilot, None))

    def close(self) -> None:
        """Close the session's transport (on a `VehicleLink`, just this client's channel)."""
        self.session.transport.close()

    def run(self, action: str, seq: int | None = None) -> CommandOutcome:
        """One action by name (`set_current`/`set-current` needs `seq`); ValueError if unknown."""
        name = action.replace("-", "_")
        if name not in ACTIONS:
            raise ValueError(f"command must be one of {', '.join(ACTIONS)}, got {action!r}")
        if name == "set_current":
            if seq is None:
                raise ValueError("set_current needs seq, the mission item to fly next")
            return self.set_current(seq)
        handler: Callable[[], CommandOutcome] = getattr(self, name)
        return handler()

    def command(self, command: int, *params: float) -> CommandOutcome:
        return send_command(self.session, command, _params(*params), self.policy)

    def arm(self) -> CommandOutcome:
        return self.command(ARM_DISARM, 1.0)

    def disarm(self) -> CommandOutcome:
        return self.command(ARM_DISARM, 0.0)

    def start(self) -> CommandOutcome:
        return self.command(MISSION_START, 0.0, 0.0)

    def rtl(self) -> CommandOutcome:
        return self.command(NAV_RETURN_TO_LAUNCH)

    def land(self) -> CommandOutcome:
        return self.command(NAV_LAND)

    def set_mode(self, name: str) -> CommandOutcome:
        table = self._modes()
        try:
            param2, param3 = table.set_mode_params(name)
        except KeyError as exc:
            raise CommandUnsupportedError(DO_SET_MODE, str(exc.args[0])) from None
        return self.command(DO_SET_MODE, float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), param2, param3)

    def hold(self) -> CommandOutcome:
        first, *fallbacks = _HOLD_MODES[self._modes().family]
        try:
            return self.set_mode(first)
        except CommandRejectedError as exc:
            if not fallbacks or exc.result not in _FALLBACK_RESULTS:
                raise
            return self.set_mode(fallbacks[0])

    def resume(self) -> CommandOutcome:
        return self.set_mode(_MISSION_MODES[self._modes().family])

    def set_current(self, seq: int) -> CommandOutcome:
        if not 0 <= seq <= 65535:
            raise ValueError(f"seq must be 0..65535, got {seq}")
        try:
            return self.command(DO_SET_MISSION_CURRENT, float(seq))
        except CommandRejectedError as exc:
            if exc.result != MavResult.UNSUPPORTED:
                raise
        started = self.session.clock()
        retries = set_current_item(self.session, seq, self.policy)
        return CommandOutcome(
            DO_SET_MISSION_CURRENT,
            MavResult.ACCEPTED.name,
            attempts=retries + 1,
            duration_s=self.session.clock() - started,
            via="MISSION_SET_CURRENT",
        )

    def _modes(self) -> ModeTable:
        autopilot, vehicle_type = self._kind()
        table = mode_table(autopilot, vehicle_type)
        if table is None:
            raise CommandUnsupportedError(
                DO_SET_MODE, f"the flight modes of autopilot {autopilot} are not known"
            )
        return table
