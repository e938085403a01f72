"""The state feed: every watched change reaches each stream, in order, and state events come
between them; the track buffer keeps the newest positions."""

from __future__ import annotations

import asyncio
import dataclasses
import threading

from hypothesis import given
from hypothesis import strategies as st

from gcs_planner.vehicles.feed import CHANGE_FIELDS, StateFeed, StreamEvent, changed_fields, follow
from gcs_planner.vehicles.track import TrackBuffer, TrackPoint
from mission.link.telemetry import FenceState, MissionProgress, Position, VehicleState

MODES = ["AUTO", "BRAKE", "LOITER", "RTL"]


def test_the_issue_s_fields_are_watched() -> None:
    issue = {"mode", "armed", "mission.current_seq", "fence.breached", "fence.breach_count"}
    assert issue <= set(CHANGE_FIELDS)


def test_changed_fields_names_exactly_what_differs() -> None:
    before = VehicleState(connected=True, armed=False, mode="STABILIZE")
    moved = dataclasses.replace(before, position=Position(1.0, 2.0, 3.0, 4.0))
    assert changed_fields(before, moved) == ()  # a position alone is not a change
    after = dataclasses.replace(
        before,
        armed=True,
        mission=MissionProgress(current_seq=3, total=9, state="active"),
        fence=FenceState(breached=True, breach_count=1),
    )
    assert set(changed_fields(before, after)) == {
        "armed",
        "mission.current_seq",
        "mission.state",
        "fence.breached",
        "fence.breach_count",
    }
    assert changed_fields(None, VehicleState()) == ()


class Vehicle:
    """Stands in for the tracker: its state now, which the feed and the stream observe."""

    def __init__(self) -> None:
        self.now = VehicleState()

    def state(self) -> VehicleState:
        return self.now

    def becomes(self, feed: StateFeed, state: VehicleState) -> None:
        self.now = state
        feed.observe(self.state)


@given(st.lists(st.sampled_from(MODES), min_size=1, max_size=60))
def test_every_change_observed_from_another_thread_is_streamed_in_order(modes: list[str]) -> None:
    async def run() -> tuple[list[StreamEvent], list[str]]:
        feed, vehicle = StateFeed(), Vehicle()
        observed = [m for i, m in enumerate(modes) if i == 0 or modes[i - 1] != m]

        def produce() -> None:
            for mode in modes:  # as fast as the link's reader could
                vehicle.becomes(feed, VehicleState(connected=True, mode=mode))

        async def until_all_changes_and_a_state() -> list[StreamEvent]:
            events: list[StreamEvent] = []
            async for event in follow(feed, vehicle.state, 0.01):
                events.append(event)
                changes = sum(e.name == "change" for e in events)
                if changes == len(observed) and event.name == "state":
                    return events
            return events

        stream = asyncio.ensure_future(until_all_changes_and_a_state())
        while feed.subscriber_count() == 0:
            await asyncio.sleep(0)
        await asyncio.to_thread(produce)
        return await asyncio.wait_for(stream, 30), observed

    events, observed = asyncio.run(run())
    assert events[0].name == "state"
    changes = [event for event in events if event.name == "change"]
    assert [event.state.mode for event in changes] == observed
    assert changes[0].changed == ("connected", "mode")
    assert all(event.changed == ("mode",) for event in changes[1:])
    assert events[-1].name == "state" and events[-1].state.mode == observed[-1]  # then periodic


def test_state_events_come_while_nothing_changes() -> None:
    async def run() -> list[StreamEvent]:
        feed, vehicle = StateFeed(), Vehicle()
        vehicle.becomes(feed, VehicleState(connected=True, mode="AUTO"))
        events: list[StreamEvent] = []
        async for event in follow(feed, vehicle.state, 0.01):
            events.append(event)
            if len(events) == 3:
                vehicle.now = VehicleState(connected=False, mode="AUTO")  # nobody observes it
            if len(events) == 6:
                return events
        return events

    events = asyncio.run(asyncio.wait_for(run(), 30))
    assert [event.name for event in events] == ["state"] * 3 + ["change"] + ["state"] * 2
    assert all(event.state.mode == "AUTO" for event in events)
    assert events[3].changed == ("connected",) and events[3].state.connected is False


def test_a_closed_subscriber_is_dropped() -> None:
    feed = StateFeed()

    async def subscribe_and_leave() -> None:
        async for _ in follow(feed, VehicleState, 0.01):
            break

    asyncio.run(subscribe_and_leave())
    assert feed.subscriber_count() == 0
    done = threading.Event()

    def observe() -> None:
        feed.observe(lambda: VehicleState(connected=True))
        done.set()

    threading.Thread(target=observe).start()
    assert done.wait(5)  # nobody to wake, nothing blocks


@given(
    st.integers(min_value=1, max_value=20),
    st.lists(st.floats(min_value=0, max_value=1e9), max_size=60),
    st.floats(min_value=0, max_value=1e9),
)
def test_the_track_keeps_the_newest_points_oldest_first(
    capacity: int, times: list[float], since_s: float
) -> None:
    buffer = TrackBuffer(capacity)
    points = [TrackPoint(t, 1.0, 2.0, 3.0, 4.0) for t in sorted(times)]
    for point in points:
        buffer.append(point)
    kept = points[-capacity:] if points else []
    assert buffer.since(None) == kept and len(buffer) == len(kept)
    assert buffer.since(since_s) == [p for p in kept if p.t_s > since_s]
