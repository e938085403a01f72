"""One configured vehicle's link, kept open for the service's whole run by a supervisor thread.

The supervisor opens the vehicle's URL once and runs a `VehicleLink` on it (the GCS heartbeat
at 1 Hz; telemetry, uploads and commands share the transport). It opens it again only when the
link has ended: the transport failed (a serial device unplugged, a TCP peer gone) or the
vehicle stayed silent for `silent_reopen_s`. It never holds two transports to one vehicle at a
time (a serial port can be opened only once). A failed open or a failed link waits with
exponential back-off (`Backoff`) before the next attempt; a link that had heard the vehicle
starts the back-off again from its first step.

State outlives the links: one `VehicleTracker`, `TrackBuffer` and `StateFeed` per vehicle are
fed by whichever link is open, so a reconnect does not forget where the vehicle was.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from gcs_planner.core.config import VehicleConfig
from gcs_planner.vehicles.errors import LinkNotOpenError, VehicleSilentError
from gcs_planner.vehicles.feed import StateFeed
from gcs_planner.vehicles.track import TrackBuffer, TrackPoint
from mission.link.errors import MissionLinkError
from mission.link.messages import (
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    GlobalPositionInt,
    Heartbeat,
    Message,
)
from mission.link.results import RetryPolicy
from mission.link.telemetry import VehicleState, VehicleTracker
from mission.link.transport import Transport
from mission.link.vehicle_link import VehicleLink

LOG = logging.getLogger(__name__)

TransportOpener = Callable[[str, int, int], Transport]  # (url, source system, source component)
WATCH_PERIOD_S = 0.2
SILENT_REOPEN_S = 10.0
OPEN_WAIT_S = 10.0  # how long a caller may wait for an open attempt under way to end


@dataclass(frozen=True, slots=True)
class Backoff:
    first_s: float = 0.5
    max_s: float = 5.0

    def __post_init__(self) -> None:
        if not 0 < self.first_s <= self.max_s:
            raise ValueError(f"back-off needs 0 < first_s <= max_s, got {self}")

    def after(self, delay_s: float) -> float:
        return min(delay_s * 2.0, self.max_s)


@dataclass(frozen=True, slots=True)
class LinkStatus:
    open: bool
    opens: int  # transports opened so far
    error: str | None  # why the link is not open, or why it was last reopened (not redacted)


def default_opener(url: str, source_system: int, source_component: int) -> Transport:
    from mission.link.mavlink_adapter import open_transport

    return open_transport(url, source_system, source_component)


class LiveLink:
    """The supervised link of one vehicle; see the module docstring."""

    def __init__(
        self,
        vehicle: VehicleConfig,
        policy: RetryPolicy,
        track_points: int,
        opener: TransportOpener = default_opener,
        backoff: Backoff = Backoff(),
        silent_reopen_s: float = SILENT_REOPEN_S,
    ) -> None:
        self.vehicle = vehicle
        self.policy = policy
        self.opener = opener
        self.backoff = backoff
        self.silent_reopen_s = silent_reopen_s
        self.tracker = VehicleTracker(vehicle.target_system, vehicle.target_component)
        self.track = TrackBuffer(track_points)
        self.feed = StateFeed()
        self.command_lock = threading.Lock()  # one command at a time: ACKs name only the command
        self._changed = threading.Condition()
        self._link: VehicleLink | None = None
        self._attempting = False
        self._opens = 0
        self._error: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def name(self) -> str:
        return self.vehicle.name

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(
                target=self._supervise, name=f"vehicle-link-{self.name}", daemon=True
            )
            self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        with self._changed:
            link = self._link
            self._changed.notify_all()
        if link is not None:
            link.close()
        if self._thread is not None:
            self._thread.join(timeout_s)

    def state(self) -> VehicleState:
        return self.tracker.state()

    def status(self) -> LinkStatus:
        with self._changed:
            return LinkStatus(open=self._link is not None, opens=self._opens, error=self._error)

    def connected_link(self) -> VehicleLink:
        """The open link of a vehicle heard within the heartbeat timeout, or raises
        `LinkNotOpenError` / `VehicleSilentError` at once."""
        with self._changed:
            link = self._link
            if link is not None and self.tracker.state().connected:
                return link
        raise self._unavailable()

    def wait_connected(self, timeout_s: float) -> VehicleLink:
        """`connected_link()`, waiting up to `timeout_s` for the vehicle (and, when an open
        attempt is under way at the end, up to `OPEN_WAIT_S` more for its outcome)."""
        now = time.monotonic()
        deadline, last_chance = now + timeout_s, now + timeout_s + OPEN_WAIT_S
        with self._changed:
            while not self._stop.is_set():
                link = self._link
                if link is not None and self.tracker.state().connected:
                    return link
                now = time.monotonic()
                if now >= last_chance or (now >= deadline and not self._attempting):
                    break
                until = deadline if now < deadline else last_chance
                self._changed.wait(min(until - now, WATCH_PERIOD_S))
        raise self._unavailable()

    def _unavailable(self) -> LinkNotOpenError | VehicleSilentError:
        with self._changed:
            is_open, error = self._link is not None, self._error
        if not is_open:
            return LinkNotOpenError(self.name, error)
        age_s = self.tracker.state().last_heartbeat_s
        return VehicleSilentError(self.name, self.vehicle.target_system, age_s)

    # -- the supervisor thread ----------------------------------------------------------------

    def _supervise(self) -> None:
        delay_s = self.backoff.first_s
        last_reason = ""
        while not self._stop.is_set():
            link = self._open()
            if link is None:
                if self._stop.wait(delay_s):
                    break
                delay_s = self.backoff.after(delay_s)
                continue
            reason, failed, heard = self._watch(link)
            link.close()
            self._set_link(None, None if self._stop.is_set() else reason)
            if self._stop.is_set():
                break
            level = logging.DEBUG if reason == last_reason else logging.INFO
            LOG.log(level, "vehicle %s: %s", self.name, reason)
            last_reason = reason
            if heard:
                delay_s = self.backoff.first_s
            if failed:
                if self._stop.wait(delay_s):
                    break
                delay_s = self.backoff.after(delay_s)

    def _open(self) -> VehicleLink | None:
        with self._changed:
            self._attempting = True
        try:
            transport = self.opener(self.vehicle.url, GCS_SYSTEM_ID, GCS_COMPONENT_ID)
        except (MissionLinkError, ValueError, OSError) as exc:
            if str(exc) != self.status().error:
                LOG.warning("vehicle %s: %s", self.name, exc)
            self._set_link(None, str(exc))
            return None
        if self._stop.is_set():
            transport.close()
            return None
        link = VehicleLink(
            transport, self.vehicle.target_system, self.vehicle.target_component, self.policy
        )
        link.router.subscribe(self._on_message)
        link.start()
        self._set_link(link, None)
        return link

    def _set_link(self, link: VehicleLink | None, error: str | None) -> None:
        with self._changed:
            if link is not None:
                self._opens += 1
            self._link, self._error, self._attempting = link, error, False
            self._changed.notify_all()

    def _watch(self, link: VehicleLink) -> tuple[str, bool, bool]:
        """Until the link ends: (why, whether it failed, whether it heard the vehicle)."""
        opened_s = time.monotonic()
        heard = False
        while not self._stop.wait(WATCH_PERIOD_S):
            self.feed.observe(self.tracker.state)  # the heartbeat timing out is a change too
            if link.router.closed:
                return f"the link failed: {link.router.error or 'closed'}", True, heard
            age_s = link.tracker.state().last_heartbeat_s  # heard on this link
            heard = heard or age_s is not None
            silent_s = age_s if age_s is not None else time.monotonic() - opened_s
            if silent_s > self.silent_reopen_s:
                return f"no heartbeat for {silent_s:.0f} s: reopening the link", False, heard
        return "stopped", False, heard

    def _on_message(self, msg: Message) -> None:
        """On the link's reader thread: fold the message into the vehicle's state."""
        self.tracker.update(msg)
        state = self.tracker.state()
        if isinstance(msg, GlobalPositionInt) and msg.src_system == self.vehicle.target_system:
            position = state.position
            if position is not None:
                self.track.append(
                    TrackPoint(
                        t_s=time.time(),
                        lat_deg=position.lat_deg,
                        lon_deg=position.lon_deg,
                        alt_amsl_m=position.alt_amsl_m,
                        alt_rel_m=position.alt_rel_m,
                    )
                )
        self.feed.observe(self.tracker.state)
        if isinstance(msg, Heartbeat):
            with self._changed:
                self._changed.notify_all()
