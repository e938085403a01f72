"""The transport interface the protocol code talks to, and an in-memory pair for unit tests.

A transport sends and receives `mission.link.messages` dataclasses. It stamps the sender's
system/component ids on every message it delivers, like a real MAVLink link does.
"""

from __future__ import annotations

import dataclasses
import queue
from typing import Protocol

from mission.link.errors import MissionLinkError
from mission.link.messages import Message


class TransportClosedError(MissionLinkError):
    """The transport was closed (locally or by the peer)."""


class Transport(Protocol):
    """A bidirectional MAVLink link carrying our message dataclasses."""

    @property
    def system_id(self) -> int: ...

    @property
    def component_id(self) -> int: ...

    def send(self, msg: Message) -> None:
        """Send one message (fire and forget: the link may lose it)."""

    def recv(self, timeout_s: float) -> Message | None:
        """The next message, or None when nothing arrived within `timeout_s` seconds."""

    def close(self) -> None:
        """Release the link; further calls may raise `TransportClosedError`."""


class MemoryTransport:
    """One end of an in-memory link (see `memory_pair`)."""

    def __init__(
        self,
        inbox: queue.Queue[Message | None],
        outbox: queue.Queue[Message | None],
        system_id: int,
        component_id: int,
    ) -> None:
        self._inbox = inbox
        self._outbox = outbox
        self._system_id = system_id
        self._component_id = component_id
        self._closed = False

    @property
    def system_id(self) -> int:
        return self._system_id

    @property
    def component_id(self) -> int:
        return self._component_id

    def send(self, msg: Message) -> None:
        if self._closed:
            raise TransportClosedError("transport is closed")
        stamped = dataclasses.replace(
            msg, src_system=self._system_id, src_component=self._component_id
        )
        self._outbox.put(stamped)

    def recv(self, timeout_s: float) -> Message | None:
        if self._closed:
            raise TransportClosedError("transport is closed")
        try:
            msg = self._inbox.get(timeout=max(timeout_s, 0.0))
        except queue.Empty:
            return None
        if msg is None:  # the peer closed: wake up and report it
            self._closed = True
            raise TransportClosedError("peer closed the transport")
        return msg

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._outbox.put(None)


def memory_pair(
    ids_a: tuple[int, int] = (255, 190), ids_b: tuple[int, int] = (1, 1)
) -> tuple[MemoryTransport, MemoryTransport]:
    """Two connected transports: what one sends, the other receives (lossless, in order).

    `ids_a`/`ids_b` are the (system, component) ids each end stamps on what it sends.
    """
    a_to_b: queue.Queue[Message | None] = queue.Queue()
    b_to_a: queue.Queue[Message | None] = queue.Queue()
    end_a = MemoryTransport(inbox=b_to_a, outbox=a_to_b, system_id=ids_a[0], component_id=ids_a[1])
    end_b = MemoryTransport(inbox=a_to_b, outbox=b_to_a, system_id=ids_b[0], component_id=ids_b[1])
    return end_a, end_b
