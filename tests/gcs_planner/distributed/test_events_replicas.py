"""SSE across API replicas (scale-out mode, a real worker, Redis, both databases): a client that
follows a plan on one replica and reconnects to the other with `Last-Event-ID` gets every later
event once, in order, and the final one; after the plan ended it still gets what it missed."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.core.config import Settings
from gcs_planner.distributed.events import event_key
from tests.gcs_planner.distributed.plan_cluster import (
    Plans,
    long_body,
    scale_settings,
    wait_for,
    workers,
)

Event = tuple[str, str, dict[str, Any]]  # (id, name, data)


@pytest.fixture
def settings(tmp_path: Path, postgres_url: str, redis_prefix: str) -> Settings:
    """PostgreSQL only: these run real worker processes; the storage they use is tested on
    both databases (test_plan_runs.py)."""
    return scale_settings(tmp_path, postgres_url, redis_prefix)


@pytest.fixture
def replicas(settings: Settings) -> Iterator[tuple[TestClient, TestClient]]:
    with ExitStack() as stack:
        first = stack.enter_context(TestClient(create_app(settings)))
        second = stack.enter_context(TestClient(create_app(settings)))
        yield first, second


def read_events(
    client: TestClient, plan_id: str, last_event_id: str | None = None, stop_after: int = 0
) -> list[Event]:
    """The stream's events, until it ends (or `stop_after` events, then the client leaves)."""
    headers = {"Last-Event-ID": last_event_id} if last_event_id else {}
    events: list[Event] = []
    fields: dict[str, str] = {}
    with client.stream("GET", f"/v1/plans/{plan_id}/events", headers=headers) as response:
        assert response.status_code == 200
        for line in response.iter_lines():
            if line:
                name, _, value = line.partition(": ")
                fields[name] = value
                continue
            if "data" in fields:  # a blank line ends an event
                data = json.loads(fields["data"])
                events.append((fields.get("id", ""), fields.get("event", "message"), data))
            fields = {}
            if stop_after and len(events) >= stop_after:
                break
    return events


def assert_in_order_once(events: list[Event]) -> None:
    keys = [event_key(event_id) for event_id, _, _ in events]
    assert None not in keys
    assert keys == sorted(keys, key=lambda key: key or (0, 0)) and len(set(keys)) == len(keys)


def test_a_client_resumes_on_the_other_replica(
    settings: Settings, replicas: tuple[TestClient, TestClient]
) -> None:
    first, second = replicas
    with workers(settings):
        response = first.post("/v1/plans", json=long_body(iterations=9_000))
        plan_id = response.json()["id"]
        before = read_events(first, plan_id, stop_after=6)
        after = read_events(second, plan_id, last_event_id=before[-1][0])
    assert_in_order_once(before + after)
    assert [name for _, name, _ in after].count("done") == 1 and after[-1][1] == "done"
    assert after[-1][2]["status"] == "feasible"
    iterations = [data["iteration"] for _, name, data in before + after if name == "progress"]
    assert iterations == sorted(iterations)  # progress never goes back across the replicas


def test_a_client_back_after_the_end_gets_what_it_missed_from_either_replica(
    settings: Settings, replicas: tuple[TestClient, TestClient]
) -> None:
    first, second = replicas
    plans = Plans(settings)
    try:
        with workers(settings):
            plan_id = first.post("/v1/plans", json=long_body(iterations=3_000)).json()["id"]
            seen = read_events(first, plan_id, stop_after=2)
            wait_for(lambda: plans.get(plan_id).status, lambda status: status == "feasible")
        rest_a = read_events(first, plan_id, last_event_id=seen[-1][0])
        rest_b = read_events(second, plan_id, last_event_id=seen[-1][0])
    finally:
        plans.close()
    assert rest_a == rest_b
    assert_in_order_once(seen + rest_b)
    assert rest_b[-1][1] == "done"
    assert read_events(second, plan_id, last_event_id=rest_b[-1][0]) == [
        (rest_b[-1][0], "done", rest_b[-1][2])
    ]  # it saw everything but the end is sent again, with the same id
