"""The event hub: events published from other threads reach asyncio subscribers in order."""

from __future__ import annotations

import asyncio
import threading

from gcs_planner.jobs.events import SUBSCRIBER_QUEUE_SIZE, EventHub


def test_events_from_a_thread_reach_only_the_plans_subscribers() -> None:
    async def scenario() -> tuple[list[int], list[int], int]:
        hub = EventHub()
        first = hub.subscribe("a")
        other = hub.subscribe("b")

        def publish() -> None:
            for step in range(5):
                hub.publish("a", {"iteration": step})

        worker = threading.Thread(target=publish)
        worker.start()
        worker.join(timeout=5)
        got = []
        for _ in range(5):
            event = await first.next_event(timeout_s=5)
            assert event is not None
            got.append(event["iteration"])
        nothing = await other.next_event(timeout_s=0.05)
        hub.unsubscribe(first)
        hub.unsubscribe(other)
        return got, [] if nothing is None else [nothing["iteration"]], hub.subscriber_count("a")

    got, other, remaining = asyncio.run(scenario())
    assert got == [0, 1, 2, 3, 4]
    assert other == [] and remaining == 0


def test_a_slow_subscriber_keeps_the_newest_events() -> None:
    async def scenario() -> list[int]:
        hub = EventHub()
        subscription = hub.subscribe("a")
        for step in range(SUBSCRIBER_QUEUE_SIZE + 10):
            hub.publish("a", {"iteration": step})
        await asyncio.sleep(0)  # let the loop run the queued callbacks
        received = []
        while (event := await subscription.next_event(timeout_s=0.05)) is not None:
            received.append(event["iteration"])
        return received

    received = asyncio.run(scenario())
    assert len(received) == SUBSCRIBER_QUEUE_SIZE
    assert received[-1] == SUBSCRIBER_QUEUE_SIZE + 9 and received == sorted(received)


def test_publishing_to_a_closed_loop_drops_the_subscriber() -> None:
    hub = EventHub()

    async def subscribe() -> None:
        hub.subscribe("a")

    asyncio.run(subscribe())  # the loop is closed once run() returns
    hub.publish("a", {"iteration": 1})
    assert hub.subscriber_count("a") == 0
