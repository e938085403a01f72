"""`MockAutopilot`: a SITL-free vehicle on real sockets, running the mission protocol server.

One thread owns the link: it applies the seeded faults to what arrives and what leaves, feeds
the `MissionServer`, sends a heartbeat and `MISSION_CURRENT` every second (and at once to a GCS
it hears from for the first time), and writes the state file after each accepted mission
upload (a mission file: PX4's, which has no home item, with the vehicle's home row in front).
Every message handled is logged at debug level.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from types import TracebackType

from mission.items import MissionItem, MissionType
from mission.link.mavlink_adapter import open_transport
from mission.link.messages import AUTOPILOT_COMPONENT_ID, Heartbeat, Message, Targeted
from mission.link.transport import Transport, TransportClosedError
from mission.mock.faults import DelayLine, FaultConfig, seeded_models
from mission.mock.profiles import profile_named
from mission.mock.reject import parse_reject
from mission.mock.server import MissionServer
from mission.mock.state import load_state, save_state
from mission.mock.track import TrackSample, TrackWriter
from mission.mock.vehicle import MockVehicle

log = logging.getLogger(__name__)

DEFAULT_HOME = (-35.363262, 149.165237, 584.09)  # ArduPilot SITL's CMAC field
HEARTBEAT_PERIOD_S = 1.0
_MAX_WAIT_S = 0.1


class MockAutopilot:
    """A vehicle for tests and demos: `with MockAutopilot("udpin:127.0.0.1:0") as ap: ...`.

    `reject` is a `MissionResult` code (or its name, e.g. "NO_SPACE") the vehicle refuses uploads
    with (NO_SPACE and DENIED answer `MISSION_COUNT`, others the first item), or
    `mission.mock.NO_ANSWER` / "NO_ANSWER" (it ignores every mission message).
    `latency_ms` is added in each direction.
    """

    def __init__(
        self,
        listen: str,
        profile: str = "ardupilot",
        system_id: int = 1,
        home: tuple[float, float, float] = DEFAULT_HOME,
        capacity: int = 700,
        state_path: str | Path | None = None,
        loss: float = 0.0,
        duplicate: float = 0.0,
        reorder: float = 0.0,
        latency_ms: float = 0,
        reject: int | str | None = None,
        seed: int | None = None,
        transport: Transport | None = None,
        speedup: float = 1.0,
        cruise_m_s: float = 12.0,
        track_path: str | Path | None = None,
    ) -> None:
        """`transport` replaces the socket named by `listen` (e.g. one end of `memory_pair`).

        The vehicle flies (`mission.mock.vehicle`) with simulated time `speedup` times faster
        than the wall clock, at `cruise_m_s` until a `DO_CHANGE_SPEED`; `track_path` gets the
        flown track as CSV (`mission.mock.track`).
        """
        if not 1 <= system_id <= 255:
            raise ValueError(f"system_id must be 1..255, got {system_id}")
        if capacity < 0:
            raise ValueError(f"capacity must be >= 0, got {capacity}")
        self.listen = listen
        self.profile = profile_named(profile)
        self.system_id = system_id
        self.faults = FaultConfig(loss, duplicate, reorder, latency_ms)
        self.seed = seed
        self.state_path = Path(state_path) if state_path is not None else None
        if isinstance(reject, str):
            reject = parse_reject(reject)
        lat_deg, lon_deg, alt_m = home
        self.server = MissionServer(
            self.profile,
            MissionItem.home(lat_deg, lon_deg, alt_m).with_seq(0),
            capacity=capacity,
            reject=reject,
            on_stored=self._stored,
        )
        if self.state_path is not None:
            stored = self.server.from_mission_file(load_state(self.state_path))
            self.server.lists[MissionType.MISSION] = stored
        self.vehicle = MockVehicle(
            self.profile.name, self.profile.autopilot, self.server, home, time.monotonic(),
            speedup=speedup, cruise_m_s=cruise_m_s, on_sample=self._write_track,
        )  # fmt: skip
        self.track_path = Path(track_path) if track_path is not None else None
        self._track: TrackWriter | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._transport: Transport | None = transport
        self.uploads_accepted = 0
        self.last_stored_s: float | None = None  # time.monotonic() of the last accepted upload

    # -- lifecycle ----------------------------------------------------------------------

    def start(self) -> MockAutopilot:
        """Open the socket (raises if it cannot) and run the vehicle in a daemon thread."""
        if self._thread is not None:
            raise RuntimeError("mock autopilot already started")
        if self._transport is None:
            self._transport = open_transport(self.listen, self.system_id, AUTOPILOT_COMPONENT_ID)
        if self.track_path is not None:
            self._track = TrackWriter(self.track_path)
        self._thread = threading.Thread(target=self._run, name="mock-autopilot", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        if self._transport is not None:
            self._transport.close()
        if self._track is not None:
            with self._lock:
                self._track.close()

    def __enter__(self) -> MockAutopilot:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port) of a listening link (`udpin:`/`tcpin:`)."""
        bound: tuple[str, int] | None = getattr(self._transport, "local_address", None)
        if bound is None:
            raise RuntimeError(f"{self.listen} is not a listening link (or not started)")
        return bound

    @property
    def connect_url(self) -> str:
        """The URL a GCS connects to this vehicle with (udpout:/tcp: to the bound port)."""
        host, port = self.address
        scheme = "tcp" if self.listen.startswith("tcpin:") else "udpout"
        return f"{scheme}:{host}:{port}"

    def mission(self, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
        """A copy of the stored list of `mission_type` (thread-safe)."""
        with self._lock:
            return list(self.server.lists[mission_type])

    def _write_track(self, sample: TrackSample) -> None:
        if self._track is not None:
            self._track.write(sample)

    def _stored(self, mission_type: int, items: list[MissionItem]) -> None:
        self.vehicle.mission_stored(mission_type, items)
        self.uploads_accepted += 1
        self.last_stored_s = time.monotonic()
        if self.state_path is not None and mission_type == MissionType.MISSION:
            save_state(self.state_path, self.server.as_mission_file(items))

    # -- the vehicle loop ---------------------------------------------------------------

    def _run(self) -> None:
        transport = self._transport
        assert transport is not None
        inbound_model, outbound_model = seeded_models(self.faults, self.seed)
        inbound: DelayLine[Message] = DelayLine()
        outbound: DelayLine[Message] = DelayLine()
        next_heartbeat_s = time.monotonic()
        peers: set[tuple[int, int]] = set()

        def queue_out(messages: list[Message], now: float) -> None:
            for msg in messages:
                for delay_s in outbound_model.delivery_delays_s():
                    outbound.push(msg, now + delay_s)

        try:
            while not self._stop.is_set():
                now = time.monotonic()
                with self._lock:
                    for msg in inbound.pop_due(now):
                        log.debug("%s rx %s", self.profile.name, msg)
                        queue_out(self.server.handle(msg, now), now)
                        queue_out(self.vehicle.handle(msg, now), now)
                    queue_out(self.server.tick(now), now)
                    queue_out(self.vehicle.tick(now), now)
                    if now >= next_heartbeat_s:
                        next_heartbeat_s = now + HEARTBEAT_PERIOD_S
                        queue_out([self._heartbeat(), self.vehicle.mission_current()], now)
                    timer_s = self.server.next_timer_s()
                    flight_s = self.vehicle.next_due_s()
                for msg in outbound.pop_due(now):
                    log.debug("%s tx %s", self.profile.name, msg)
                    transport.send(msg)
                timers = (next_heartbeat_s, timer_s, flight_s, inbound.next_due_s(),
                          outbound.next_due_s())  # fmt: skip
                wake_s = min(t for t in timers if t is not None)
                msg_in = transport.recv(min(max(wake_s - time.monotonic(), 0.0), _MAX_WAIT_S))
                if msg_in is not None and self._greet(msg_in, peers):
                    next_heartbeat_s = time.monotonic()
                if msg_in is not None and self._for_us(msg_in):
                    arrived = time.monotonic()
                    for delay_s in inbound_model.delivery_delays_s():
                        inbound.push(msg_in, arrived + delay_s)
        except (TransportClosedError, OSError) as exc:
            if not self._stop.is_set():
                log.warning("mock autopilot link failed: %s", exc)

    @staticmethod
    def _greet(msg: Message, peers: set[tuple[int, int]]) -> bool:
        """True for the first message of a new GCS: it gets a heartbeat at once (not in 1 s)."""
        sender = (msg.src_system, msg.src_component)
        if sender in peers:
            return False
        peers.add(sender)
        return True

    def _for_us(self, msg: Message) -> bool:
        if not isinstance(msg, Targeted):
            return False
        return msg.target_system in (0, self.system_id) and msg.target_component in (
            0,
            AUTOPILOT_COMPONENT_ID,
        )

    def _heartbeat(self) -> Heartbeat:
        return self.vehicle.heartbeat()
