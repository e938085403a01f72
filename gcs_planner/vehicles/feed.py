"""State changes of one vehicle, fanned out from the link's threads to event streams.

`StateFeed.observe(snapshot)` is called from any thread (the link's reader on every message, the
supervisor a few times a second, so the heartbeat timing out is seen too). Every observation in
which one of `CHANGE_FIELDS` differs from the one before is kept, numbered, in a bounded history,
and each subscriber's event loop is woken with `call_soon_threadsafe` (no link thread ever waits
for a client). `follow()` turns that into a stream: each change in order, and the latest state
(observed by the stream itself first) whenever `period_s` passes without an event; because
the history and the latest state are updated under one lock, a state event never shows a
watched field that no change event announced. A subscriber that falls more than `HISTORY`
changes behind skips the oldest (the next event then names every field that differs from what
it was sent last).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import threading
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from typing import Any

from mission.link.telemetry import VehicleState

HISTORY = 256
CHANGE_FIELDS = (
    "connected",
    "armed",
    "mode",
    "mission.current_seq",
    "mission.state",
    "last_reached_seq",
    "fence.breached",
    "fence.breach_count",
)


def _field(state: VehicleState, dotted: str) -> Any:
    value: Any = state
    for name in dotted.split("."):
        value = getattr(value, name)
    return value


def changed_fields(before: VehicleState | None, after: VehicleState) -> tuple[str, ...]:
    """The `CHANGE_FIELDS` that differ (against a never-heard vehicle when `before` is None)."""
    reference = before if before is not None else VehicleState()
    return tuple(name for name in CHANGE_FIELDS if _field(reference, name) != _field(after, name))


@dataclass(eq=False)
class Subscription:
    loop: asyncio.AbstractEventLoop
    cursor: int  # the number of the last change this subscriber was given
    woken: asyncio.Event = field(default_factory=asyncio.Event)

    async def wait(self, timeout_s: float) -> None:
        """Until a change is observed or `timeout_s` passes."""
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self.woken.wait(), max(timeout_s, 0.0))
        self.woken.clear()


@dataclass(frozen=True, slots=True)
class StreamEvent:
    """One event of `follow()`: "change" (with the fields that changed) or "state"."""

    name: str
    state: VehicleState
    changed: tuple[str, ...]


class StateFeed:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._latest: VehicleState | None = None
        self._sequence = 0
        self._history: collections.deque[tuple[int, VehicleState]] = collections.deque(
            maxlen=HISTORY
        )
        self._subscriptions: set[Subscription] = set()

    def observe(self, snapshot: Callable[[], VehicleState]) -> None:
        """Take `snapshot()` under the feed's lock (observations from two threads stay in
        order); keep it as a change and wake the subscribers when a watched field changed."""
        with self._lock:
            state = snapshot()
            changed = changed_fields(self._latest, state)
            self._latest = state
            if not changed:
                return
            self._sequence += 1
            self._history.append((self._sequence, state))
            subscriptions = list(self._subscriptions)
        for subscription in subscriptions:
            try:
                subscription.loop.call_soon_threadsafe(subscription.woken.set)
            except RuntimeError:  # its loop has closed: the client is gone
                self.unsubscribe(subscription)

    def latest(self) -> VehicleState | None:
        with self._lock:
            return self._latest

    def subscribe(self) -> tuple[Subscription, VehicleState | None]:
        """Call from a coroutine: a subscription (woken on the running loop) and the latest
        observed state, taken together so that no change falls between them."""
        with self._lock:
            subscription = Subscription(asyncio.get_running_loop(), self._sequence)
            self._subscriptions.add(subscription)
            return subscription, self._latest

    def unsubscribe(self, subscription: Subscription) -> None:
        with self._lock:
            self._subscriptions.discard(subscription)

    def subscriber_count(self) -> int:
        with self._lock:
            return len(self._subscriptions)

    def take(self, subscription: Subscription) -> tuple[list[VehicleState], VehicleState | None]:
        """The changes after the subscription's cursor (which moves past them), and the latest."""
        with self._lock:
            changes = [state for number, state in self._history if number > subscription.cursor]
            subscription.cursor = self._sequence
            return changes, self._latest


async def follow(
    feed: StateFeed, snapshot: Callable[[], VehicleState], period_s: float
) -> AsyncIterator[StreamEvent]:
    """The state now, then every change in order and the latest state whenever `period_s`
    passes without an event. Before a state event the stream observes `snapshot()` itself,
    so it is fresh (and a change it reveals is announced first) even while no link feeds it."""
    loop = asyncio.get_running_loop()
    feed.observe(snapshot)
    subscription, latest = feed.subscribe()
    try:
        sent = latest if latest is not None else snapshot()
        yield StreamEvent("state", sent, ())
        due_s = loop.time() + period_s
        while True:
            await subscription.wait(due_s - loop.time())
            if loop.time() >= due_s:
                feed.observe(snapshot)
            changes, latest = feed.take(subscription)
            for state in changes:
                changed = changed_fields(sent, state)
                yield StreamEvent("change" if changed else "state", state, changed)
                sent = state
                due_s = loop.time() + period_s
            if loop.time() >= due_s:
                state = latest if latest is not None else snapshot()
                changed = changed_fields(sent, state)
                yield StreamEvent("change" if changed else "state", state, changed)
                sent = state
                due_s = loop.time() + period_s
    finally:
        feed.unsubscribe(subscription)
