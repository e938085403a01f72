"""Fan-out of plan events from worker threads to SSE subscribers on the event loop.

`publish` may be called from any thread; each subscriber owns an asyncio queue that is fed
through its loop's `call_soon_threadsafe`, so the event loop never blocks on a worker.
"""

from __future__ import annotations

import asyncio
import threading
from dataclasses import dataclass, field
from typing import Any

SUBSCRIBER_QUEUE_SIZE = 256


@dataclass(eq=False)
class Subscription:
    plan_id: str
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue[dict[str, Any]] = field(
        default_factory=lambda: asyncio.Queue(SUBSCRIBER_QUEUE_SIZE)
    )

    async def next_event(self, timeout_s: float) -> dict[str, Any] | None:
        """The next event, or None when none came within `timeout_s`."""
        try:
            return await asyncio.wait_for(self.queue.get(), timeout_s)
        except TimeoutError:
            return None

    def offer(self, event: dict[str, Any]) -> None:
        """Queue an event; a subscriber too slow to keep up loses progress, not the final event."""
        if self.queue.full():
            self.queue.get_nowait()
        self.queue.put_nowait(event)


class EventHub:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._subscriptions: dict[str, set[Subscription]] = {}

    def subscribe(self, plan_id: str) -> Subscription:
        """Call from a coroutine: the subscription delivers on the running loop."""
        subscription = Subscription(plan_id, asyncio.get_running_loop())
        with self._lock:
            self._subscriptions.setdefault(plan_id, set()).add(subscription)
        return subscription

    def unsubscribe(self, subscription: Subscription) -> None:
        with self._lock:
            subscribers = self._subscriptions.get(subscription.plan_id)
            if subscribers is not None:
                subscribers.discard(subscription)
                if not subscribers:
                    del self._subscriptions[subscription.plan_id]

    def subscriber_count(self, plan_id: str) -> int:
        with self._lock:
            return len(self._subscriptions.get(plan_id, ()))

    def publish(self, plan_id: str, event: dict[str, Any]) -> None:
        with self._lock:
            subscribers = list(self._subscriptions.get(plan_id, ()))
        for subscription in subscribers:
            try:
                subscription.loop.call_soon_threadsafe(subscription.offer, dict(event))
            except RuntimeError:  # the loop has closed: the subscriber is gone
                self.unsubscribe(subscription)
