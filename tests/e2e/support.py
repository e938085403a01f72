"""A real uvicorn server in a thread, on a socket bound to a free loopback port."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import uvicorn
from fastapi import FastAPI

from tests.mission.mock.flying import local

START_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 30.0


class ServerThread:
    """`with ServerThread(app) as server:` serves `app` at `server.base_url` in the block."""

    def __init__(self, app: FastAPI) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        port = int(self.sock.getsockname()[1])
        self.base_url = f"http://127.0.0.1:{port}"
        config = uvicorn.Config(
            app, log_level="warning", lifespan="on", timeout_graceful_shutdown=5
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(
            target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True
        )

    def __enter__(self) -> ServerThread:
        self.thread.start()
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("uvicorn did not start")
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(STOP_TIMEOUT_S)
        self.sock.close()
        if self.thread.is_alive():
            raise RuntimeError("uvicorn did not stop")


def wait_ready(client: httpx.Client, timeout_s: float = START_TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if client.get("/readyz").status_code == 200:
            return
        time.sleep(0.05)
    raise AssertionError(f"not ready: {client.get('/readyz').json()}")


def sse_events(
    client: httpx.Client, path: str, timeout_s: float = 120.0
) -> Iterator[tuple[str, dict[str, Any]]]:
    """(event name, data) pairs of a server-sent event stream, until the server ends it."""
    deadline = time.monotonic() + timeout_s
    with client.stream("GET", path, timeout=httpx.Timeout(timeout_s)) as response:
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/event-stream")
        name = "message"
        for line in response.iter_lines():
            if time.monotonic() > deadline:
                raise AssertionError("the event stream did not end in time")
            if line.startswith("event: "):
                name = line.removeprefix("event: ")
            elif line.startswith("data: "):
                yield name, json.loads(line.removeprefix("data: "))
                name = "message"


def poll(client: httpx.Client, path: str, until: set[str], timeout_s: float = 60.0) -> Any:
    deadline = time.monotonic() + timeout_s
    body: Any = None
    while time.monotonic() < deadline:
        body = client.get(path).json()
        if body["status"] in until:
            return body
        time.sleep(0.05)
    raise AssertionError(f"{path} still {body}")


def vehicle_state(client: httpx.Client, name: str = "uav") -> dict[str, Any]:
    """The `state` of `GET /v1/vehicles/{name}` (asserting a 200)."""
    response = client.get(f"/v1/vehicles/{name}")
    assert response.status_code == 200, response.text
    state: dict[str, Any] = response.json()["state"]
    return state


def east_of_home_m(state: dict[str, Any]) -> float:
    """How far east of home a vehicle state is, once airborne above 25 m and armed; else -1."""
    position = state["position"]
    if position is None or position["alt_rel_m"] < 25 or state["armed"] is not True:
        return -1.0
    return local(position["lat_deg"], position["lon_deg"])[1]
