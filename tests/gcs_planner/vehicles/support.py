"""Helpers of the vehicle tests: an event-stream recorder, a vehicle that never answers commands,
and a serial port (a pseudo-terminal) bridged to a mock autopilot's UDP socket."""

from __future__ import annotations

import os
import select
import socket
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import httpx

from gcs_planner.vehicles.feed import CHANGE_FIELDS
from mission.link.mavlink_adapter import open_transport
from mission.link.messages import AUTOPILOT_COMPONENT_ID, Heartbeat, MavAutopilot, MavType
from tests.e2e.support import sse_events

T = TypeVar("T")
WAIT_S = 30.0


def wait_for(read: Callable[[], T], done: Callable[[T], bool], timeout_s: float = WAIT_S) -> T:
    """Poll `read()` every 20 ms until `done(value)`; the value (AssertionError on timeout)."""
    deadline = time.monotonic() + timeout_s
    value = read()
    while not done(value):
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s; last value {value}")
        time.sleep(0.02)
        value = read()
    return value


def field_of(data: dict[str, Any], dotted: str) -> Any:
    value: Any = data
    for name in dotted.split("."):
        value = value[name]
    return value


def unannounced_changes(events: list[tuple[str, dict[str, Any]]]) -> list[str]:
    """Where consecutive events differ in a watched field their `changed` does not name (or a
    `change` event names nothing / a `state` event names something): empty when sound."""
    problems = []
    for index in range(1, len(events)):
        (_, before), (name, after) = events[index - 1], events[index]
        differs = {f for f in CHANGE_FIELDS if field_of(before, f) != field_of(after, f)}
        if differs != set(after["changed"]) or (name == "change") != bool(differs):
            says = after["changed"]
            problems.append(f"event {index} ({name}): differs in {differs}, says {says}")
    return problems


class EventRecorder:
    """Reads `path` (a vehicle's event stream) in a thread into `events` until `close()`."""

    def __init__(self, base_url: str, path: str) -> None:
        self.base_url = base_url
        self.path = path
        self.events: list[tuple[str, dict[str, Any]]] = []
        self.error: Exception | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)

    def __enter__(self) -> EventRecorder:
        self._thread.start()
        wait_for(lambda: len(self.events), lambda n: n > 0 or self.error is not None)
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(WAIT_S)
        assert not self._thread.is_alive(), "the event stream did not close"

    def _read(self) -> None:
        try:
            with httpx.Client(base_url=self.base_url, timeout=WAIT_S) as client:
                for name, data in sse_events(client, self.path, timeout_s=300.0):
                    self.events.append((name, data))
                    if self._stop.is_set():
                        return
        except Exception as exc:  # noqa: BLE001 - the test reads it from `error`
            self.error = exc


class DeafVehicle:
    """A vehicle that sends its heartbeat (an ArduCopter) and never answers anything."""

    def __init__(self) -> None:
        self.transport = open_transport("udpin:127.0.0.1:0", 1, AUTOPILOT_COMPONENT_ID)
        host, port = self.transport.local_address or ("", 0)
        self.connect_url = f"udpout:{host}:{port}"
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> DeafVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.transport.close()

    def _run(self) -> None:
        heartbeat = Heartbeat(type=MavType.QUADROTOR, autopilot=MavAutopilot.ARDUPILOTMEGA)
        while not self._stop.is_set():
            self.transport.send(heartbeat)  # to whoever sent last (udpin answers its peer)
            self.transport.recv(0.3)


class SerialBridge:
    """A pseudo-terminal whose far end is bridged to a UDP address (a mock autopilot's udpin
    socket): the near end is a real serial device, reachable through the symlink `path`
    (like /dev/serial/by-id). `unplug()` closes the terminal (readers get EIO) and removes
    the link; `plug()` makes a new terminal behind the same path."""

    def __init__(self, path: Path, udp_address: tuple[str, int]) -> None:
        self.path = path
        self.udp_address = udp_address
        self.device = ""
        self._master = -1
        self._slave = -1
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def plug(self) -> SerialBridge:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line discipline: bytes pass unchanged
        self.device = os.ttyname(self._slave)
        self.path.unlink(missing_ok=True)
        self.path.symlink_to(self.device)
        self._stop.clear()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()
        return self

    def unplug(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        self.path.unlink(missing_ok=True)
        os.close(self._master)
        os.close(self._slave)

    def open_count(self) -> int:
        """How many descriptors of this process are open on the device, not counting the
        bridge's own."""
        fds = Path("/proc/self/fd")
        count = 0
        for fd in fds.iterdir():
            try:
                target = str(fd.readlink())
            except OSError:
                continue
            if target == self.device and int(fd.name) != self._slave:
                count += 1
        return count

    def _pump(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.connect(self.udp_address)
            while not self._stop.is_set():
                readable, _, _ = select.select([self._master, sock.fileno()], [], [], 0.1)
                for source in readable:
                    try:
                        if source == sock.fileno():
                            os.write(self._master, sock.recv(65536))
                        else:
                            sock.send(os.read(self._master, 65536))
                    except OSError:  # the vehicle's socket is not there (yet): drop the bytes
                        continue
