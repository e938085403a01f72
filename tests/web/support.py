"""A real `gcs-planner serve` process and Debian's Chromium driven by Playwright.

Chromium comes from apt (`apt-get install -y chromium`, done here when `/usr/bin/chromium` is
missing), never from `playwright install`."""

from __future__ import annotations

import fcntl
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from tests.gcs_planner.api.support import free_tcp_port

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
APT_TIMEOUT_S = 900
START_TIMEOUT_S = 60.0
REPO = Path(__file__).resolve().parents[2]


def ensure_chromium() -> Path:
    """Debian's Chromium, installed with apt-get when missing (root or passwordless sudo)."""
    if CHROMIUM.exists():
        return CHROMIUM
    apt = shutil.which("apt-get")
    if apt is None:
        pytest.fail("no /usr/bin/chromium and no apt-get to install it")
    prefix = [] if os.geteuid() == 0 else ["sudo", "-n"]
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    # Parallel test workers install it once: the others wait on the lock, then find it.
    with (Path(tempfile.gettempdir()) / "gcs-planner-chromium.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not CHROMIUM.exists():
            for command in ([apt, "update"], [apt, "install", "-y", "chromium"]):
                subprocess.run([*prefix, *command], check=True, env=env, timeout=APT_TIMEOUT_S)
    if not CHROMIUM.exists():
        pytest.fail("apt-get install chromium did not provide /usr/bin/chromium")
    return CHROMIUM


@contextmanager
def serve(db: Path, token: str | None = None, extra_args: Sequence[str] = ()) -> Iterator[str]:
    """`gcs-planner serve` in its own process group on a free loopback port; its base URL."""
    port = free_tcp_port()
    env = {**os.environ}
    env.pop("GCS_PLANNER_API_TOKEN", None)
    if token is not None:
        env["GCS_PLANNER_API_TOKEN"] = token
    command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(port), "--db", str(db)]
    process = subprocess.Popen(
        [*command, "--workers", "1", "--log-level", "warning", *extra_args],
        cwd=REPO,
        env=env,
        start_new_session=True,
    )
    base_url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            try:
                if httpx.get(f"{base_url}/readyz", timeout=5.0).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline or process.poll() is not None:
                raise RuntimeError("gcs-planner serve did not become ready")
            time.sleep(0.1)
        yield base_url
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)


@contextmanager
def mock_vehicle(home: str, speedup: float = 20.0) -> Iterator[str]:
    """`gcs-planner mock-autopilot` on a free loopback UDP port; the URL the service dials."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = int(probe.getsockname()[1])
    command = [sys.executable, "-m", "gcs_planner", "mock-autopilot"]
    process = subprocess.Popen(
        [
            *command,
            "--listen",
            f"udpin:127.0.0.1:{port}",
            "--home",
            home,
            "--speedup",
            str(speedup),
        ],
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
    )
    try:
        yield f"udpout:127.0.0.1:{port}"
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
        process.wait(timeout=30)


CROWDED_THREATS = 100
CROWDED_NODES = 40
CROWDED_ITERATIONS = 400  # a few seconds of planning: tens of progress events


def crowded_scenario() -> dict[str, Any]:
    """The built-in terrain's scenario with 100 threats on a 10 x 10 grid between start and
    goal, 2 km apart with a 100 m radius: wide corridors (over 1 km with the danger margin)
    stay free between them, so a path exists."""
    xs = np.linspace(17000.0, 32000.0, 10)
    ys = np.linspace(1000.0, 22000.0, 10)
    threats = [{"x_m": float(x), "y_m": float(y), "radius_m": 100.0} for x in xs for y in ys]
    return {
        "version": 1,
        "name": "crowded",
        "origin": {"lat_deg": 36.44625, "lon_deg": -84.41375},
        "terrain": {"builtin": "jacksboro"},
        "start": {"x_m": 21500, "y_m": 2500, "agl_m": 120},
        "goal": {"x_m": 27500, "y_m": 21000, "agl_m": 120},
        "threats": threats,
        "uav": {"diameter_m": 2, "danger_margin_m": 150, "min_agl_m": 60, "max_agl_m": 350},
        "weights": {"length": 1, "threat": 1, "altitude": 1, "smoothness": 1},
    }


def render_lags_ms(log: Sequence[dict[str, Any]]) -> list[float]:
    """Each logged progress event's arrival -> the frame that showed it (window.__progressLog
    entries), in milliseconds; an event never drawn counts as infinite."""
    return [
        float("inf") if entry["drawnMs"] is None else entry["drawnMs"] - entry["receivedMs"]
        for entry in log
    ]
