"""Resumable plan events: every SSE event has an `id:`, and a client that reconnects with
`Last-Event-ID` gets the events it missed and always the final one.

First the event hub's backlog on its own, then `GET /v1/plans/{id}/events` with a real plan."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.jobs.events import BACKLOG_EVENTS, BACKLOG_PLANS, EventHub, plan_event
from tests.gcs_planner.api.support import make_settings, plan_body, scenario, tiny_grid, wait_until

Event = tuple[str, str, dict[str, Any]]  # (id, event name, data)


def drain(hub: EventHub, plan_id: str, last_event_id: str | None) -> tuple[bool, list[int]]:
    """(resumed, iterations queued at once) of a fresh subscription."""

    async def run() -> tuple[bool, list[int]]:
        subscription = hub.subscribe(plan_id, last_event_id)
        got = []
        while not subscription.queue.empty():
            got.append(subscription.queue.get_nowait()["iteration"])
        hub.unsubscribe(subscription)
        return subscription.resumed, got

    return asyncio.run(run())


def publish(hub: EventHub, plan_id: str, iterations: range) -> list[str]:
    ids = []
    for iteration in iterations:
        hub.publish(plan_id, plan_event("running", iteration, 100, 1.0))
        ids.append(hub._backlogs[plan_id].events[-1][1]["id"])
    return ids


def test_the_backlog_replays_what_a_client_missed() -> None:
    hub = EventHub()
    ids = publish(hub, "a", range(1, 6))
    publish(hub, "b", range(1, 3))  # another plan's events do not leak in
    assert len(set(ids)) == 5
    assert drain(hub, "a", ids[1]) == (True, [3, 4, 5])
    assert drain(hub, "a", ids[-1]) == (True, [])
    assert drain(hub, "a", None) == (False, [])  # a new client starts from the stored state
    assert drain(hub, "a", "not-an-id") == (False, [])
    assert drain(hub, "a", EventHub().epoch + "-3") == (False, [])  # another run's id


def test_a_client_older_than_the_backlog_is_not_resumed() -> None:
    hub = EventHub()
    ids = publish(hub, "a", range(BACKLOG_EVENTS + 3))
    assert drain(hub, "a", ids[1]) == (False, [])  # events after it were dropped
    resumed, got = drain(hub, "a", ids[3])
    assert resumed and got == list(range(4, BACKLOG_EVENTS + 3))


def test_only_the_newest_plans_keep_a_backlog() -> None:
    hub = EventHub()
    [first] = publish(hub, "plan-0", range(1, 2))
    for index in range(1, BACKLOG_PLANS + 1):
        publish(hub, f"plan-{index}", range(1, 2))
    assert len(hub._backlogs) == BACKLOG_PLANS
    assert drain(hub, "plan-0", first) == (False, [])
    publish(hub, "plan-0", range(2, 3))  # its backlog starts again: what came before is unknown
    assert drain(hub, "plan-0", first) == (False, [])


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    settings = make_settings(tmp_path_factory.mktemp("events"), max_particles=500)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def stream(
    client: TestClient, plan_id: str, last_event_id: str | None = None, stop_after: int = 0
) -> list[Event]:
    """The (id, name, data) events of one connection; `stop_after` > 0 hangs up early."""
    headers = {} if last_event_id is None else {"Last-Event-ID": last_event_id}
    events: list[Event] = []
    with client.stream("GET", f"/v1/plans/{plan_id}/events", headers=headers) as response:
        assert response.status_code == 200
        fields: dict[str, str] = {}
        for line in response.iter_lines():
            if line:  # "name: value" lines of one event, in any order
                key, _, value = line.partition(": ")
                fields[key] = value
                continue
            if "data" in fields:  # a blank line ends the event
                events.append((fields.get("id", ""), fields["event"], json.loads(fields["data"])))
                if len(events) == stop_after:
                    break
            fields = {}
    return events


def sequence(event_id: str) -> int:
    return int(event_id.rpartition("-")[2])


def start_plan(client: TestClient) -> str:
    # ~0.5 s of real planning: progress events about 50 ms apart
    body = plan_body(scenario=scenario(tiny_grid()), particles=500, iterations=1000, nodes=4)
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 202, response.text
    return str(response.json()["id"])


def test_a_client_that_reconnects_gets_what_it_missed_and_the_end(client: TestClient) -> None:
    plan_id = start_plan(client)
    first = stream(client, plan_id, stop_after=2)
    assert all(event_id for event_id, _, _ in first)
    rest = stream(client, plan_id, last_event_id=first[-1][0])
    assert rest[-1][1] == "done" and rest[-1][2]["status"] == "feasible"
    assert [name for _, name, _ in rest].count("done") == 1
    seen = [sequence(event_id) for event_id, _, _ in first + rest]
    assert all(event_id for event_id, _, _ in rest)
    assert min(seen[2:]) > seen[1]  # nothing the client already had is sent again
    iterations = [data["iteration"] for _, _, data in first + rest]
    assert iterations == sorted(iterations)


def test_ids_let_a_finished_stream_resume_anywhere(client: TestClient) -> None:
    plan_id = start_plan(client)
    whole = stream(client, plan_id)
    wait_until(
        lambda: client.get(f"/v1/plans/{plan_id}").json(), lambda b: b["status"] != "running"
    )
    live = stream(client, plan_id)  # a new client of a finished plan: the final state only
    assert [(name, data["status"]) for _, name, data in live] == [("done", "feasible")]
    progress = [event for event in whole if event[1] == "progress"]
    assert len(progress) >= 3
    middle = progress[len(progress) // 2][0]
    resumed = stream(client, plan_id, last_event_id=middle)
    later = [event for event in whole if event[0] and sequence(event[0]) > sequence(middle)]
    assert [event_id for event_id, _, _ in resumed] == [event_id for event_id, _, _ in later]
    assert resumed[-1][1] == "done"
    at_the_end = stream(client, plan_id, last_event_id=whole[-1][0])
    assert [name for _, name, _ in at_the_end] == ["done"]  # always the final event
    stranger = stream(client, plan_id, last_event_id="0123-99")
    assert [name for _, name, _ in stranger] == ["done"]
