"""Plan events across processes (scale-out mode): a Redis stream per plan, and pub/sub.

`publish` (from a worker, the sweep or an API replica) appends the event to the plan's stream
(capped at `BACKLOG_EVENTS`, expiring `STREAM_TTL_S` after the last event) and publishes it, with
the stream entry's id as the event id, in one script: publishers never interleave, so the stream
order is the order every subscriber sees. Each API process runs one pattern-subscriber thread
(`RedisEventHub.start`) that feeds the local SSE subscriptions; a subscription drops any event
whose id is not newer than the last it delivered, so none is delivered twice or out of order.
A client reconnecting with `Last-Event-ID` (to any replica) is sent the stream's entries after
it, when the stream still holds them all; after the listener reconnects to Redis, every
subscription catches up from the stream, so a lost connection loses no event either.
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
import threading
from dataclasses import dataclass, field
from typing import Any

import redis

from gcs_planner.distributed.names import Names
from gcs_planner.jobs.events import Subscription

LOG = logging.getLogger(__name__)
BACKLOG_EVENTS = 256  # per plan, as the local hub's backlog
STREAM_TTL_S = 3600
CONNECT_TIMEOUT_S = 2.0
SOCKET_TIMEOUT_S = 5.0
LISTEN_POLL_S = 0.5
RECONNECT_DELAYS_S = (0.1, 0.5, 1.0, 2.0)
NO_EVENT_ID = "0-0"  # the snapshot id of a plan with no event yet: resuming from it replays all
_STREAM_ID = re.compile(r"^(\d{1,20})-(\d{1,20})$")

# XADD, EXPIRE and PUBLISH at once; the message is "<entry id> <event json>".
_PUBLISH_SCRIPT = """
local id = redis.call('XADD', KEYS[1], 'MAXLEN', ARGV[1], '*', 'event', ARGV[2])
redis.call('EXPIRE', KEYS[1], ARGV[3])
redis.call('PUBLISH', KEYS[2], id .. ' ' .. ARGV[2])
return id
"""

EventKey = tuple[int, int]


def redis_client(url: str, name: str = "gcs-planner") -> redis.Redis:
    """A client with short timeouts: a Redis server that is down is an error, never a hang.
    Its connections carry `name` (CLIENT LIST shows who is who)."""
    return redis.Redis.from_url(
        url,
        socket_connect_timeout=CONNECT_TIMEOUT_S,
        socket_timeout=SOCKET_TIMEOUT_S,
        health_check_interval=10,
        client_name=name,
    )


def event_key(event_id: str | None) -> EventKey | None:
    """The order of a stream entry id ("<ms>-<seq>"); None for anything else."""
    match = _STREAM_ID.match(event_id.strip()) if event_id is not None else None
    return None if match is None else (int(match[1]), int(match[2]))


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


class RedisPlanEvents:
    """Publishes plan events (workers, the sweep, API replicas); subscribes to nothing."""

    def __init__(self, client: redis.Redis, names: Names) -> None:
        self.client = client
        self.names = names
        self._script = client.register_script(_PUBLISH_SCRIPT)

    def publish(self, plan_id: str, event: dict[str, Any]) -> str | None:
        """The event's id, or None when Redis could not take it (logged: SSE clients still get
        the final status, which the route re-reads from the database)."""
        keys = [self.names.plan_stream(plan_id), self.names.plan_channel(plan_id)]
        try:
            entry = self._script(keys=keys, args=[BACKLOG_EVENTS, json.dumps(event), STREAM_TTL_S])
        except redis.RedisError as exc:
            LOG.warning("plan %s: event %s not published: %s", plan_id, event.get("status"), exc)
            return None
        return _text(entry)

    def events_after(self, plan_id: str, after: str) -> list[tuple[str, dict[str, Any]]]:
        """The stream's entries after the id `after`, oldest first."""
        entries = self.client.xrange(self.names.plan_stream(plan_id), min=f"({after}") or []
        return [(_text(entry_id), _decode(fields)) for entry_id, fields in entries]


def _decode(fields: dict[Any, Any] | None) -> dict[str, Any]:
    fields = fields or {}
    raw = fields.get(b"event", fields.get("event", b"{}"))
    event: dict[str, Any] = json.loads(raw)
    return event


@dataclass(eq=False)
class RedisSubscription(Subscription):
    last_key: EventKey = (0, 0)  # of the newest event delivered: older ones are dropped
    holding: bool = True  # live events wait in `held` while the backlog is being read
    held: list[tuple[str, dict[str, Any]]] = field(default_factory=list)


class RedisEventHub(RedisPlanEvents):
    """`EventHub`'s interface over Redis, for one API process (`start` its listener first)."""

    def __init__(self, client: redis.Redis, names: Names) -> None:
        super().__init__(client, names)
        self._lock = threading.Lock()
        self._subscriptions: dict[str, set[RedisSubscription]] = {}
        self._stopping = threading.Event()
        self._listener: threading.Thread | None = None
        self._channel_prefix = names.plan_channel("")

    # lifecycle ---------------------------------------------------------------------------------

    def start(self) -> None:
        self._stopping.clear()
        self._listener = threading.Thread(target=self._listen, name="plan-events", daemon=True)
        self._listener.start()

    def stop(self) -> None:
        self._stopping.set()
        if self._listener is not None:
            self._listener.join(LISTEN_POLL_S + SOCKET_TIMEOUT_S)

    # EventHub's interface ----------------------------------------------------------------------

    def subscribe(self, plan_id: str, last_event_id: str | None = None) -> RedisSubscription:
        """Call from a coroutine. With the id of the last event a client saw, the queue is
        pre-filled with the events after it when the stream still holds them all (`resumed`);
        otherwise `snapshot_id` is the id to give the stored state sent instead."""
        subscription = RedisSubscription(plan_id, asyncio.get_running_loop())
        with self._lock:
            self._subscriptions.setdefault(plan_id, set()).add(subscription)
        backlog: list[tuple[str, dict[str, Any]]] = []
        after = event_key(last_event_id)
        try:
            if after is not None and last_event_id is not None and self._complete_after(
                plan_id, after
            ):
                subscription.resumed = True
                backlog = self.events_after(plan_id, last_event_id.strip())
                subscription.last_key = after
                subscription.snapshot_id = backlog[-1][0] if backlog else last_event_id.strip()
            else:
                subscription.snapshot_id = self._newest_id(plan_id)
                subscription.last_key = event_key(subscription.snapshot_id) or (0, 0)
        except redis.RedisError as exc:  # live events only; the route re-reads the database
            LOG.warning("plan %s: event backlog unavailable: %s", plan_id, exc)
            subscription.resumed, subscription.snapshot_id = False, NO_EVENT_ID
        with self._lock:  # on the loop's thread: into the queue now, before the route looks
            subscription.holding = False
            held, subscription.held = subscription.held, []
            for entry_id, event in (*backlog, *held):
                self._deliver_locked(subscription, entry_id, event, on_loop=True)
        return subscription

    def unsubscribe(self, subscription: Subscription) -> None:
        with self._lock:
            subscribers = self._subscriptions.get(subscription.plan_id)
            if subscribers is not None and isinstance(subscription, RedisSubscription):
                subscribers.discard(subscription)
                if not subscribers:
                    del self._subscriptions[subscription.plan_id]

    def subscriber_count(self, plan_id: str) -> int:
        with self._lock:
            return len(self._subscriptions.get(plan_id, ()))

    # the stream --------------------------------------------------------------------------------

    def _complete_after(self, plan_id: str, after: EventKey) -> bool:
        """The stream still holds every entry after `after`: none was ever trimmed, or its
        oldest entry is not newer than `after` (trimming removes the oldest first)."""
        try:
            info: Any = self.client.xinfo_stream(self.names.plan_stream(plan_id))
        except redis.ResponseError:  # no such stream: expired, or no event yet
            return False
        if info.get("entries-added") == info.get("length"):
            return True
        first = info.get("first-entry")
        first_key = event_key(_text(first[0])) if first else None
        return first_key is not None and first_key <= after

    def _newest_id(self, plan_id: str) -> str:
        newest = self.client.xrevrange(self.names.plan_stream(plan_id), count=1) or []
        return _text(newest[0][0]) if newest else NO_EVENT_ID

    # delivery ----------------------------------------------------------------------------------

    def _deliver_locked(
        self,
        subscription: RedisSubscription,
        entry_id: str,
        event: dict[str, Any],
        on_loop: bool = False,
    ) -> None:
        if subscription.holding:
            subscription.held.append((entry_id, event))
            return
        key = event_key(entry_id)
        if key is None or key <= subscription.last_key:
            return  # delivered already (the backlog and the live message overlap)
        subscription.last_key = key
        stamped = {**event, "id": entry_id}
        if on_loop:
            subscription.offer(stamped)
            return
        try:
            subscription.loop.call_soon_threadsafe(subscription.offer, stamped)
        except RuntimeError:  # the loop has closed: the subscriber is gone
            self._subscriptions.get(subscription.plan_id, set()).discard(subscription)

    def _dispatch(self, plan_id: str, entry_id: str, event: dict[str, Any]) -> None:
        with self._lock:
            for subscription in list(self._subscriptions.get(plan_id, ())):
                self._deliver_locked(subscription, entry_id, event)

    def _catch_up(self) -> None:
        """After (re)subscribing: what each subscription may have missed meanwhile."""
        with self._lock:
            waiting = [
                (plan_id, subscription.last_key)
                for plan_id, subscriptions in self._subscriptions.items()
                for subscription in subscriptions
                if not subscription.holding
            ]
        for plan_id, (ms, seq) in waiting:
            for entry_id, event in self.events_after(plan_id, f"{ms}-{seq}"):
                self._dispatch(plan_id, entry_id, event)

    # the listener thread -----------------------------------------------------------------------

    def _listen(self) -> None:
        failures = 0
        while not self._stopping.is_set():
            try:
                self._listen_once()
                failures = 0
            except redis.RedisError as exc:
                delay_s = RECONNECT_DELAYS_S[min(failures, len(RECONNECT_DELAYS_S) - 1)]
                failures += 1
                LOG.warning("plan events: Redis connection lost (%s); again in %ss", exc, delay_s)
                self._stopping.wait(delay_s)
            except Exception:  # a bug here must not end event delivery for the process
                LOG.exception("plan events: the listener hit an error; it carries on")
                self._stopping.wait(RECONNECT_DELAYS_S[-1])

    def _listen_once(self) -> None:
        pubsub = self.client.pubsub()
        try:
            pubsub.psubscribe(self.names.plan_channel_pattern)
            while not self._stopping.is_set():
                message = pubsub.get_message(timeout=LISTEN_POLL_S)
                if message is None:
                    continue
                if message["type"] == "psubscribe":
                    self._catch_up()
                elif message["type"] == "pmessage":
                    self._on_message(_text(message["channel"]), _text(message["data"]))
        finally:
            pubsub.close()

    def _on_message(self, channel: str, data: str) -> None:
        entry_id, _, payload = data.partition(" ")
        if not channel.startswith(self._channel_prefix):
            return
        try:
            event = json.loads(payload)
        except json.JSONDecodeError:
            LOG.warning("plan events: a message on %s is not JSON", channel)
            return
        self._dispatch(channel.removeprefix(self._channel_prefix), entry_id, event)
