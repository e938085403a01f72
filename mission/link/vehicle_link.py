"""A long-lived link to one vehicle: telemetry, commands and the mission protocol on one transport.

`VehicleLink` starts a `MessageRouter` on the transport (which sends the GCS `HEARTBEAT`,
`MAV_TYPE_GCS`, at 1 Hz), feeds a `VehicleTracker` from it, and hands out clients that share
the transport through their own router channels: `mission_client()` (upload, download, clear,
set current: the existing `MissionClient` API) and `commander()` (arm, start, hold, ...).
"""

from __future__ import annotations

import logging
import time
from types import TracebackType

from mission.link.actions import VehicleCommander
from mission.link.client import MissionClient
from mission.link.errors import ConnectionFailedError
from mission.link.messages import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    CommandAck,
    Heartbeat,
    Message,
    MissionAck,
    MissionCount,
    MissionCurrent,
    MissionItemInt,
    MissionRequest,
    MissionRequestInt,
)
from mission.link.results import RetryPolicy
from mission.link.router import MessageRouter
from mission.link.session import Clock, Session
from mission.link.telemetry import VehicleState, VehicleTracker
from mission.link.transport import Transport

log = logging.getLogger(__name__)

MISSION_KINDS: tuple[type[Message], ...] = (
    Heartbeat, MissionCount, MissionRequestInt, MissionRequest, MissionItemInt, MissionAck,
    MissionCurrent,
)  # fmt: skip
COMMAND_KINDS: tuple[type[Message], ...] = (Heartbeat, CommandAck, MissionCurrent)


class VehicleLink:
    """One vehicle (target system/component) over one transport; see the module docstring."""

    def __init__(
        self,
        transport: Transport,
        target_system: int = 1,
        target_component: int = 1,
        policy: RetryPolicy | None = None,
        clock: Clock = time.monotonic,
    ) -> None:
        self.target_system = target_system
        self.target_component = target_component
        self.policy = policy or RetryPolicy()
        self.clock = clock
        self.tracker = VehicleTracker(target_system, target_component, clock)
        self.router = MessageRouter(transport, periodic=Heartbeat(), period_s=1.0, clock=clock)
        self.router.subscribe(self.tracker.update)

    def start(self) -> VehicleLink:
        self.router.start()
        return self

    def close(self) -> None:
        self.router.close()

    def __enter__(self) -> VehicleLink:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def state(self) -> VehicleState:
        return self.tracker.state()

    def wait_heartbeat(self, timeout_s: float) -> None:
        """Raises `ConnectionFailedError` when the target stays silent for `timeout_s`."""
        if not self.tracker.wait_heartbeat(timeout_s):
            raise ConnectionFailedError(
                f"no heartbeat from system {self.target_system} within {timeout_s:.1f} s"
            )

    def _session(self, kinds: tuple[type[Message], ...]) -> Session:
        channel = self.router.channel(kinds)
        session = Session(channel, self.target_system, self.target_component, self.clock)
        session.autopilot = self.tracker.autopilot_id
        return session

    def mission_client(self) -> MissionClient:
        """A mission protocol client on its own channel (closing it leaves the link open)."""
        client = MissionClient(
            self.router.channel(MISSION_KINDS),
            self.target_system,
            self.target_component,
            self.policy,
            self.clock,
        )
        client.session.autopilot = self.tracker.autopilot_id
        return client

    def commander(self, policy: RetryPolicy | None = None) -> VehicleCommander:
        """A command client on its own channel (`close()` it when done; the link stays open),
        re-sending on `policy` (default: the link's)."""
        session = self._session(COMMAND_KINDS)
        return VehicleCommander(
            session,
            policy or self.policy,
            kind=lambda: (self.tracker.autopilot_id, self.tracker.vehicle_type_id),
        )


def open_vehicle_link(
    url: str,
    target_system: int = 1,
    target_component: int = 1,
    policy: RetryPolicy | None = None,
    heartbeat_timeout_s: float = 5.0,
    source_system: int = GCS_SYSTEM_ID,
    source_component: int = GCS_COMPONENT_ID,
) -> VehicleLink:
    """Open `url`, start the link and wait for the target's heartbeat.

    Raises ValueError (bad URL) or `ConnectionFailedError` (cannot open, or silent vehicle).
    """
    from mission.link.mavlink_adapter import open_transport

    transport = open_transport(url, source_system, source_component)
    link = VehicleLink(transport, target_system, target_component, policy).start()
    try:
        link.wait_heartbeat(heartbeat_timeout_s)
    except ConnectionFailedError:
        link.close()
        raise
    log.debug("vehicle link to %s up, autopilot %s", url, link.tracker.autopilot_id)
    return link
