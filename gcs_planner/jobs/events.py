"""Fan-out of plan events from worker threads to SSE subscribers on the event loop.

`publish` may be called from any thread; each subscriber owns an asyncio queue that is fed
through its loop's `call_soon_threadsafe`, so the event loop never blocks on a worker.

Every published event gets an `id` ("<hub epoch>-<sequence>", increasing), and the hub keeps the
last `BACKLOG_EVENTS` events of the last `BACKLOG_PLANS` plans, so a client that reconnects with
`Last-Event-ID` is sent what it missed (`subscribe(plan_id, last_event_id)`). Events are built by
`plan_event` / `record_event` only.
"""

from __future__ import annotations

import asyncio
import math
import secrets
import threading
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import Any, Protocol

from gcs_planner.storage.plans import PlanRecord

SUBSCRIBER_QUEUE_SIZE = 256
BACKLOG_EVENTS = 256
BACKLOG_PLANS = 128


def plan_event(
    status: str,
    iteration: int = 0,
    of: int = 0,
    best_cost: float | None = None,
    error: str | None = None,
    best_path: list[list[float]] | None = None,
) -> dict[str, Any]:
    """The data of one plan event (the API's `PlanEvent`); a non-finite cost is sent as None.
    `best_path` (the current best free nodes, [x_m, y_m] each) is only in events that carry one."""
    best = best_cost if best_cost is not None and math.isfinite(best_cost) else None
    event: dict[str, Any] = {
        "status": status,
        "iteration": iteration,
        "of": of,
        "best_cost": best,
        "error": error,
    }
    if best_path is not None:
        event["best_path"] = best_path
    return event


def record_event(record: PlanRecord) -> dict[str, Any]:
    """The event that describes a stored plan's current state."""
    return plan_event(
        record.status,
        record.progress_iteration,
        record.progress_of,
        record.progress_best_cost,
        record.error,
    )


@dataclass
class _Backlog:
    """A plan's recent events; clients that saw nothing newer than `complete_after` resume."""

    complete_after: int
    events: deque[tuple[int, dict[str, Any]]] = field(
        default_factory=lambda: deque(maxlen=BACKLOG_EVENTS)
    )


@dataclass(eq=False)
class Subscription:
    plan_id: str
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue[dict[str, Any]] = field(
        default_factory=lambda: asyncio.Queue(SUBSCRIBER_QUEUE_SIZE)
    )
    resumed: bool = False  # the queue starts with every event after the client's Last-Event-ID
    snapshot_id: str = ""  # the id to give the stored state when sent instead of a replay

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


class PlanEventHub(Protocol):
    """What the service and the SSE route need of a hub: this process's `EventHub`, or the
    Redis hub of scale-out mode (`gcs_planner.distributed.events`), whose events cross
    processes."""

    def subscribe(self, plan_id: str, last_event_id: str | None = None) -> Subscription: ...

    def unsubscribe(self, subscription: Subscription) -> None: ...

    def subscriber_count(self, plan_id: str) -> int: ...

    def publish(self, plan_id: str, event: dict[str, Any]) -> object: ...


class EventHub:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._subscriptions: dict[str, set[Subscription]] = {}
        self.epoch = secrets.token_hex(4)  # ids of another run of the service are not resumed
        self._sequence = 0
        self._backlogs: OrderedDict[str, _Backlog] = OrderedDict()

    def subscribe(self, plan_id: str, last_event_id: str | None = None) -> Subscription:
        """Call from a coroutine: the subscription delivers on the running loop. With the id of
        the last event a client saw, the queue is pre-filled with the events after it, when the
        backlog still holds them all (`resumed`)."""
        subscription = Subscription(plan_id, asyncio.get_running_loop())
        after = self._sequence_of(last_event_id)
        with self._lock:
            self._subscriptions.setdefault(plan_id, set()).add(subscription)
            backlog = self._backlogs.get(plan_id)
            newest = backlog.events[-1][0] if backlog and backlog.events else self._sequence
            subscription.snapshot_id = self._event_id(newest)
            if backlog is not None and after is not None and after >= backlog.complete_after:
                subscription.resumed = True
                for sequence, event in backlog.events:
                    if sequence > after:
                        subscription.offer(dict(event))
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
        """Stamp the event with the next id, keep it in the plan's backlog, fan it out."""
        with self._lock:
            backlog = self._backlogs.get(plan_id)
            if backlog is None:  # nothing before now is known for this plan
                backlog = self._backlogs[plan_id] = _Backlog(complete_after=self._sequence)
                while len(self._backlogs) > BACKLOG_PLANS:
                    self._backlogs.popitem(last=False)
            self._backlogs.move_to_end(plan_id)
            self._sequence += 1
            stamped = {**event, "id": self._event_id(self._sequence)}
            if len(backlog.events) == backlog.events.maxlen:  # the oldest is about to go
                backlog.complete_after = backlog.events[0][0]
            backlog.events.append((self._sequence, stamped))
            subscribers = list(self._subscriptions.get(plan_id, ()))
        for subscription in subscribers:
            try:
                subscription.loop.call_soon_threadsafe(subscription.offer, dict(stamped))
            except RuntimeError:  # the loop has closed: the subscriber is gone
                self.unsubscribe(subscription)

    def _event_id(self, sequence: int) -> str:
        return f"{self.epoch}-{sequence}"

    def _sequence_of(self, event_id: str | None) -> int | None:
        """The sequence number of one of this hub's event ids; None for anything else."""
        if event_id is None:
            return None
        epoch, _, number = event_id.strip().partition("-")
        if epoch != self.epoch or not number.isdigit() or len(number) > 18:
            return None
        return int(number)
