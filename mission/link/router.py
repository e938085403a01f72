"""One transport shared by several users: a reader thread routes each message to whoever waits.

`MessageRouter` owns `transport.recv`: a daemon thread reads every message and hands it to each
subscriber callback (e.g. `VehicleTracker.update`) and to each `Channel` whose kinds match. A
`Channel` is itself a `Transport`, so the existing protocol code (`MissionClient`, `Session`)
runs on it unchanged while telemetry flows beside it. Sends from any thread are serialised.
A channel keeps at most `maxsize` unread messages (the oldest are dropped: a channel nobody
reads must not grow without bound). The router can also send a periodic message (the GCS
heartbeat) from its reader thread.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from types import TracebackType

from mission.link.messages import Message
from mission.link.transport import Transport, TransportClosedError

log = logging.getLogger(__name__)

Subscriber = Callable[[Message], None]
_POLL_S = 0.2


class Channel:
    """A `Transport` view of the router: receives the routed messages of `kinds` (None: all)."""

    def __init__(
        self, router: MessageRouter, kinds: tuple[type[Message], ...] | None, maxsize: int
    ) -> None:
        self._router = router
        self.kinds = kinds
        self._queue: collections.deque[Message] = collections.deque(maxlen=maxsize)
        self._ready = threading.Condition()
        self._closed = False

    @property
    def system_id(self) -> int:
        return self._router.transport.system_id

    @property
    def component_id(self) -> int:
        return self._router.transport.component_id

    def deliver(self, msg: Message) -> None:
        if self.kinds is not None and not isinstance(msg, self.kinds):
            return
        with self._ready:
            self._queue.append(msg)
            self._ready.notify()

    def send(self, msg: Message) -> None:
        if self._closed:
            raise TransportClosedError("channel is closed")
        self._router.send(msg)

    def recv(self, timeout_s: float) -> Message | None:
        with self._ready:
            if not self._queue and not self._closed and not self._router.closed:
                self._ready.wait(max(timeout_s, 0.0))
            if self._queue:
                return self._queue.popleft()
            if self._closed or self._router.closed:
                raise TransportClosedError("channel is closed")
            return None

    def wake(self) -> None:
        with self._ready:
            self._ready.notify_all()

    def close(self) -> None:
        """Leave the router (the shared transport stays open)."""
        self._closed = True
        self._router.remove_channel(self)
        self.wake()


class MessageRouter:
    """Reads `transport` in a thread and fans every message out (see the module docstring)."""

    def __init__(
        self,
        transport: Transport,
        periodic: Message | None = None,
        period_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.transport = transport
        self.periodic = periodic
        self.period_s = period_s
        self.clock = clock
        self.error: Exception | None = None  # what ended the reader, if it failed
        self._subscribers: list[Subscriber] = []
        self._channels: list[Channel] = []
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def closed(self) -> bool:
        return self._stop.is_set()

    def start(self) -> MessageRouter:
        if self._thread is None:
            self._thread = threading.Thread(target=self._read, name="mavlink-router", daemon=True)
            self._thread.start()
        return self

    def subscribe(self, callback: Subscriber) -> None:
        """Call `callback(msg)` on the reader thread for every message (keep it quick)."""
        with self._lock:
            self._subscribers.append(callback)

    def channel(
        self, kinds: tuple[type[Message], ...] | None = None, maxsize: int = 1000
    ) -> Channel:
        channel = Channel(self, kinds, maxsize)
        with self._lock:
            self._channels.append(channel)
        return channel

    def remove_channel(self, channel: Channel) -> None:
        with self._lock:
            if channel in self._channels:
                self._channels.remove(channel)

    def send(self, msg: Message) -> None:
        if self.closed:
            raise TransportClosedError("router is closed")
        with self._send_lock:
            self.transport.send(msg)

    def close(self, timeout_s: float = 2.0) -> None:
        """Stop the reader, close the transport, wake every channel (their recv then raises)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
        with self._send_lock:
            self.transport.close()
        with self._lock:
            channels = list(self._channels)
        for channel in channels:
            channel.wake()

    def __enter__(self) -> MessageRouter:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _read(self) -> None:
        next_periodic_s = self.clock()
        try:
            while not self._stop.is_set():
                if self.periodic is not None and self.clock() >= next_periodic_s:
                    next_periodic_s = self.clock() + self.period_s
                    self.send(self.periodic)
                wait_s = _POLL_S
                if self.periodic is not None:
                    wait_s = min(wait_s, max(next_periodic_s - self.clock(), 0.0))
                msg = self.transport.recv(wait_s)
                if msg is not None:
                    self._route(msg)
        except (TransportClosedError, OSError) as exc:
            if not self._stop.is_set():
                log.warning("link reader stopped: %s", exc)
                self.error = exc
        finally:
            self._stop.set()
            with self._lock:
                channels = list(self._channels)
            for channel in channels:
                channel.wake()

    def _route(self, msg: Message) -> None:
        with self._lock:
            subscribers = list(self._subscribers)
            channels = list(self._channels)
        for callback in subscribers:
            callback(msg)
        for channel in channels:
            channel.deliver(msg)
