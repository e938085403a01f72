"""Shared helpers of the API tests: scenarios, settings, waiting on a plan."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs_planner.core.config import Settings, VehicleConfig
from tests.services import api_database_url

WAIT_S = 60.0
GENTLE_HILLS = {
    "rows": 40,
    "cols": 40,
    "cell_size_m": 25.0,
    "peaks": 4,
    "peak_height_m": [20.0, 60.0],
    "peak_sigma_m": [100.0, 250.0],
}


def scenario(terrain: dict[str, Any] | None = None, threats: int = 0) -> dict[str, Any]:
    """A small valid scenario v1: 40 x 40 cells of 25 m of gentle synthetic hills by default."""
    return {
        "version": 1,
        "name": "api-test",
        "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "terrain": terrain or {"synthetic": dict(GENTLE_HILLS)},
        "start": {"x_m": 50.0, "y_m": 50.0, "agl_m": 30.0},
        "goal": {"x_m": 900.0, "y_m": 900.0, "agl_m": 30.0},
        "threats": [
            {"x_m": 400.0 + 5 * i, "y_m": 500.0, "radius_m": 60.0, "top_m": None}
            for i in range(threats)
        ],
        "uav": {"diameter_m": 1.0, "danger_margin_m": 5.0, "min_agl_m": 20.0, "max_agl_m": 400.0},
    }


def tiny_grid(size: int = 11, cell_size_m: float = 100.0) -> dict[str, Any]:
    """An inline `grid_m` terrain: `size` x `size` cells of low ripples (100 to 102 m)."""
    grid_m = [[100.0 + (row + col) % 3 for col in range(size)] for row in range(size)]
    return {"grid_m": grid_m, "cell_size_m": cell_size_m}


def wall_of_threats() -> list[dict[str, Any]]:
    """Ten unbounded threats across the default map: the real planner finds it infeasible."""
    return [
        {"x_m": 500.0, "y_m": float(y), "radius_m": 120.0, "top_m": None}
        for y in range(0, 1000, 100)
    ]


def plan_body(**overrides: Any) -> dict[str, Any]:
    body: dict[str, Any] = {
        "scenario": scenario(),
        "algorithm": "ipso",
        "particles": 30,
        "iterations": 10,
        "nodes": 6,
        "seed": 1,
        "mission": {
            "autopilot": "ardupilot",
            "alt_frame": "relative",
            "speed_m_s": 12,
            "end": "rtl",
        },
    }
    body.update(overrides)
    return body


def long_plan_body(particles: int = 2000, iterations: int = 2000, nodes: int = 4) -> dict[str, Any]:
    """A real plan with a large budget on a tiny terrain: it runs for seconds, long enough to be
    seen `running` and cancelled mid-run (the limits of `make_settings` must allow the budget)."""
    return plan_body(
        scenario=scenario(tiny_grid()), particles=particles, iterations=iterations, nodes=nodes
    )


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def make_settings(tmp_path: Path, **overrides: Any) -> Settings:
    values: dict[str, Any] = {
        "data_dir": tmp_path,
        "workers": 1,
        # the real plan job at normal priority: niced workers starve on a loaded test machine
        "worker_niceness": 0,
        "max_particles": 100,
        "max_iterations": 5000,
        "max_nodes": 30,
        "max_threats": 3,
        "max_grid_cells": 250_000,
        "max_upload_bytes": 2_000_000,
        "max_concurrent_jobs": 4,
        "upload_timeout_s": 0.5,
        "vehicles": [VehicleConfig(name="nobody", url=f"udpout:127.0.0.1:{free_udp_port()}")],
        "database_url": api_database_url(tmp_path),  # None: the SQLite file in tmp_path
    }
    values.update(overrides)
    return Settings(**values)


def wait_until(read: Callable[[], dict[str, Any]], done: Callable[[dict[str, Any]], bool]) -> Any:
    deadline = time.monotonic() + WAIT_S
    last: dict[str, Any] = {}
    while time.monotonic() < deadline:
        last = read()
        if done(last):
            return last
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting; last answer {last}")
