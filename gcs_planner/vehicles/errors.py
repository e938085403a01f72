"""Why a vehicle cannot be talked to right now. Both are `ConnectionFailedError`s, so an upload
reports them as it reported a link it could not open; the commands route maps them to 503/504."""

from __future__ import annotations

from mission.link.errors import ConnectionFailedError


class VehicleUnavailableError(ConnectionFailedError):
    def __init__(self, vehicle: str, message: str) -> None:
        self.vehicle = vehicle
        super().__init__(message)


class LinkNotOpenError(VehicleUnavailableError):
    """The service has no open link to the vehicle (it keeps trying, with back-off)."""

    def __init__(self, vehicle: str, reason: str | None) -> None:
        if reason is None:
            message = f"the link to vehicle {vehicle!r} is not open yet"
        else:
            message = f"{reason}; the link to vehicle {vehicle!r} is not open (retrying)"
        super().__init__(vehicle, message)


class VehicleSilentError(VehicleUnavailableError):
    """The link is open but the vehicle sent no heartbeat within the connection timeout."""

    def __init__(self, vehicle: str, system: int, heartbeat_age_s: float | None) -> None:
        when = (
            "since the link opened" if heartbeat_age_s is None else f"for {heartbeat_age_s:.1f} s"
        )
        super().__init__(vehicle, f"no heartbeat from vehicle {vehicle!r} (system {system}) {when}")
