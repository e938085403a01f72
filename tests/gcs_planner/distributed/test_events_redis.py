"""Plan events through the real Redis: published from any process, fed to the SSE subscriptions
of every hub in order and once each; `Last-Event-ID` resumes from the plan's stream on any hub;
a listener that loses its connection catches up from the stream."""

from __future__ import annotations

import asyncio
import threading
import time
import uuid
from collections.abc import Iterator
from typing import Any

import pytest
import redis

from gcs_planner.distributed.events import (
    BACKLOG_EVENTS,
    NO_EVENT_ID,
    RedisEventHub,
    RedisPlanEvents,
    event_key,
    redis_client,
)
from gcs_planner.distributed.names import Names
from gcs_planner.jobs.events import plan_event
from tests import services

WAIT_S = 30.0


@pytest.fixture
def names(redis_prefix: str) -> Names:
    return Names(redis_prefix)


@pytest.fixture
def hubs(names: Names) -> Iterator[tuple[RedisEventHub, RedisEventHub]]:
    """Two hubs, as in two API replicas, listening."""
    started = [RedisEventHub(redis_client(services.redis_url(), _name()), names) for _ in "ab"]
    for hub in started:
        hub.start()
    yield started[0], started[1]
    for hub in started:
        hub.stop()
        hub.client.close()


def _name() -> str:
    return f"gcsp-test-{uuid.uuid4().hex[:8]}"


def step(iteration: int) -> dict[str, Any]:
    return plan_event("running", iteration, 1000, 1.0)


def publish_steps(events: RedisPlanEvents, plan_id: str, iterations: range) -> list[str]:
    ids = [events.publish(plan_id, step(iteration)) for iteration in iterations]
    assert all(ids)
    return [str(event_id) for event_id in ids]


def listener_ids(hub: RedisEventHub) -> list[str]:
    """The Redis client ids of the hub's pattern subscriber (its connections carry its name)."""
    name = _text(hub.client.client_getname())
    return [
        str(entry["id"])
        for entry in hub.client.client_list()
        if entry.get("name") == name and int(entry.get("psub", 0)) > 0
    ]


def wait_listening(hub: RedisEventHub) -> None:
    """Until the hub's listener has subscribed (a live event then reaches it)."""
    deadline = time.monotonic() + WAIT_S
    while not listener_ids(hub):
        assert time.monotonic() < deadline, "the listener never subscribed"
        time.sleep(0.02)


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


async def collect(
    hub: RedisEventHub, plan_id: str, count: int, last_event_id: str | None = None
) -> tuple[bool, str, list[dict[str, Any]]]:
    """(resumed, snapshot id, the first `count` events) of a new subscription."""
    subscription = hub.subscribe(plan_id, last_event_id)
    got: list[dict[str, Any]] = []
    try:
        while len(got) < count:
            event = await subscription.next_event(WAIT_S)
            assert event is not None, f"only {len(got)} of {count} events came"
            got.append(event)
        extra = await subscription.next_event(0.3)
        assert extra is None, f"an event too many: {extra}"
    finally:
        hub.unsubscribe(subscription)
    return subscription.resumed, subscription.snapshot_id, got


def test_a_live_subscriber_gets_every_event_once_in_order(
    hubs: tuple[RedisEventHub, RedisEventHub], names: Names
) -> None:
    first, second = hubs
    for hub in hubs:
        wait_listening(hub)
    publisher = RedisPlanEvents(first.client, names)

    async def run() -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        task_a = asyncio.create_task(collect(first, "p", 40))
        task_b = asyncio.create_task(collect(second, "p", 40))
        await asyncio.sleep(0.3)  # both subscribed
        other = asyncio.create_task(collect(second, "other", 1))
        await asyncio.to_thread(publish_steps, publisher, "p", range(1, 41))
        await asyncio.to_thread(publish_steps, publisher, "other", range(1, 2))
        (_, _, got_a), (_, _, got_b), (_, _, got_other) = await asyncio.gather(
            task_a, task_b, other
        )
        assert [event["iteration"] for event in got_other] == [1]
        return got_a, got_b

    got_a, got_b = asyncio.run(run())
    for got in (got_a, got_b):
        assert [event["iteration"] for event in got] == list(range(1, 41))
        keys = [event_key(event["id"]) for event in got]
        assert keys == sorted(keys) and len(set(keys)) == len(keys)
    assert [event["id"] for event in got_a] == [event["id"] for event in got_b]


def test_last_event_id_resumes_on_another_hub(
    hubs: tuple[RedisEventHub, RedisEventHub], names: Names
) -> None:
    first, second = hubs
    ids = publish_steps(RedisPlanEvents(first.client, names), "p", range(1, 11))

    async def run() -> None:
        resumed, snapshot, got = await collect(second, "p", 6, last_event_id=ids[3])
        assert resumed and snapshot == ids[-1]
        assert [event["iteration"] for event in got] == [5, 6, 7, 8, 9, 10]
        assert [event["id"] for event in got] == ids[4:]
        resumed, snapshot, got = await collect(first, "p", 0, last_event_id=ids[-1])
        assert resumed and got == [] and snapshot == ids[-1]
        resumed, snapshot, got = await collect(first, "p", 0)  # a new client: the stored state
        assert not resumed and snapshot == ids[-1]
        for bad in ("not-an-id", "abcd1234-3", ""):
            resumed, _, got = await collect(first, "p", 0, last_event_id=bad)
            assert not resumed and got == []
        resumed, snapshot, got = await collect(first, "no-events", 0, last_event_id=ids[0])
        assert not resumed and snapshot == NO_EVENT_ID

    asyncio.run(run())


def test_a_client_older_than_the_stream_is_not_resumed(
    hubs: tuple[RedisEventHub, RedisEventHub], names: Names
) -> None:
    first, _ = hubs
    ids = publish_steps(RedisPlanEvents(first.client, names), "p", range(BACKLOG_EVENTS + 5))

    async def run() -> None:
        resumed, snapshot, _ = await collect(first, "p", 0, last_event_id=ids[2])
        assert not resumed and snapshot == ids[-1]  # events after it were trimmed
        resumed, _, got = await collect(first, "p", 4, last_event_id=ids[-5])
        assert resumed and [event["id"] for event in got] == ids[-4:]

    asyncio.run(run())
    assert first.client.ttl(names.plan_stream("p")) > 0  # the stream expires by itself


def test_events_published_while_subscribing_are_neither_lost_nor_doubled(
    hubs: tuple[RedisEventHub, RedisEventHub], names: Names
) -> None:
    """A publisher races many subscribe/resume cycles: each subscription sees a strictly
    increasing run of ids, and together with its backlog nothing in between is missing."""
    first, second = hubs
    wait_listening(second)
    publisher = RedisPlanEvents(first.client, names)
    total = 200
    stop = threading.Event()

    def publish_all() -> None:
        for iteration in range(1, total + 1):
            publisher.publish("p", step(iteration))
            time.sleep(0.002)
        stop.set()

    async def follow() -> list[int]:
        seen: list[int] = []
        last_id: str | None = None
        while len(seen) < total:
            subscription = second.subscribe("p", last_id)
            try:
                if last_id is not None:
                    assert subscription.resumed
                for _ in range(15):
                    event = await subscription.next_event(WAIT_S)
                    assert event is not None
                    seen.append(int(event["iteration"]))
                    last_id = str(event["id"])
                    if len(seen) == total:
                        break
            finally:
                second.unsubscribe(subscription)
        return seen

    thread = threading.Thread(target=publish_all)

    async def run() -> list[int]:
        subscription = second.subscribe("p")  # before the first event: resume from 0-0
        second.unsubscribe(subscription)
        thread.start()
        return await follow()

    seen = asyncio.run(run())
    thread.join(WAIT_S)
    assert seen == list(range(1, total + 1))


def test_a_listener_that_loses_redis_catches_up_from_the_stream(
    hubs: tuple[RedisEventHub, RedisEventHub], names: Names
) -> None:
    first, second = hubs
    wait_listening(second)
    publisher = RedisPlanEvents(first.client, names)
    admin = redis.Redis.from_url(services.redis_url())

    async def run() -> list[int]:
        subscription = second.subscribe("p")
        try:
            await asyncio.to_thread(publish_steps, publisher, "p", range(1, 4))
            got = [await subscription.next_event(WAIT_S) for _ in range(3)]
            [listener] = listener_ids(second)
            admin.client_kill_filter(_id=listener)
            await asyncio.to_thread(publish_steps, publisher, "p", range(4, 11))  # while away
            got += [await subscription.next_event(WAIT_S) for _ in range(7)]
            assert await subscription.next_event(0.5) is None
        finally:
            second.unsubscribe(subscription)
        return [int(event["iteration"]) for event in got if event is not None]

    try:
        assert asyncio.run(run()) == list(range(1, 11))
    finally:
        admin.close()
