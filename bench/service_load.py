"""Service load benchmark: plans per minute with 1 and 2 workers, and API latency while planning.

Starts `gcs-planner serve` in a subprocess on a free loopback port (its own temporary database),
then from this process:
1. throughput: submits `--plans` plans (the issue's example request on a synthetic terrain) and
   times them from the first submit to the last final status, for each worker count;
2. latency: with 2 workers kept busy by long plans (both cores planning), sends `--requests`
   sequential GET /healthz and GET /v1/plans/{id} and reports p50/p95/p99/max.

Usage: .venv/bin/python bench/service_load.py [--plans 12] [--requests 400] [--out FILE]
Prints a markdown table and writes it to bench/RESULTS_service.md (or --out).
"""

from __future__ import annotations

import argparse
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import httpx

REPO = Path(__file__).resolve().parents[1]
FINAL = {"feasible", "infeasible", "failed", "cancelled"}
WAIT_S = 600.0


def scenario() -> dict[str, Any]:
    return {
        "version": 1,
        "name": "bench",
        "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "terrain": {"synthetic": {"rows": 200, "cols": 200, "cell_size_m": 25.0, "seed": 3}},
        "start": {"x_m": 200.0, "y_m": 200.0, "agl_m": 50.0},
        "goal": {"x_m": 4700.0, "y_m": 4700.0, "agl_m": 50.0},
        "threats": [
            {"x_m": 2000.0, "y_m": 2500.0, "radius_m": 300.0, "top_m": None},
            {"x_m": 3200.0, "y_m": 3000.0, "radius_m": 250.0, "top_m": None},
        ],
        "uav": {"diameter_m": 1.0, "danger_margin_m": 10.0, "min_agl_m": 20.0, "max_agl_m": 400.0},
    }


def request(particles: int, iterations: int, seed: int) -> dict[str, Any]:
    return {
        "scenario": scenario(),
        "algorithm": "ipso",
        "particles": particles,
        "iterations": iterations,
        "nodes": 20,
        "seed": seed,
        "mission": {
            "autopilot": "ardupilot",
            "alt_frame": "relative",
            "speed_m_s": 12,
            "end": "rtl",
        },
    }


def wait_ready(
    client: httpx.Client, process: subprocess.Popen[bytes], timeout_s: float = 120
) -> None:
    """Poll `/readyz` until the process serves 200; RuntimeError if it exits or times out."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            if client.get("/readyz").status_code == 200:
                return
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline or process.poll() is not None:
            raise RuntimeError("the service did not become ready")
        time.sleep(0.1)


def stop_process(process: subprocess.Popen[bytes]) -> None:
    """SIGINT (the service's clean stop), then SIGKILL of its process group after 30 s."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@contextmanager
def service(workers: int, data_dir: Path, name: str) -> Iterator[httpx.Client]:
    port = free_port()
    env = {
        **os.environ,
        "GCS_PLANNER_MAX_ITERATIONS": "100000",
        "GCS_PLANNER_MAX_CONCURRENT_JOBS": "1000",
    }
    db = data_dir / f"{name}.sqlite3"
    command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(port), "--db", str(db)]
    process = subprocess.Popen(
        [*command, "--workers", str(workers), "--log-level", "warning"],
        cwd=REPO,
        env=env,
        start_new_session=True,
    )
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30.0) as client:
            wait_ready(client, process)
            yield client
    finally:
        stop_process(process)


def wait_final(client: httpx.Client, plan_ids: list[str]) -> dict[str, str]:
    deadline = time.monotonic() + WAIT_S
    statuses: dict[str, str] = {}
    while len(statuses) < len(plan_ids):
        if time.monotonic() > deadline:
            raise RuntimeError(f"plans did not finish: {len(statuses)}/{len(plan_ids)}")
        for plan_id in plan_ids:
            if plan_id not in statuses:
                status = client.get(f"/v1/plans/{plan_id}").json()["status"]
                if status in FINAL:
                    statuses[plan_id] = status
        time.sleep(0.1)
    return statuses


def throughput(workers: int, plans: int, data_dir: Path) -> dict[str, Any]:
    with service(workers, data_dir, f"throughput-{workers}") as client:
        started = time.perf_counter()
        ids = [
            client.post("/v1/plans", json=request(500, 200, seed)).json()["id"]
            for seed in range(plans)
        ]
        statuses = wait_final(client, ids)
        elapsed_s = time.perf_counter() - started
    feasible = sum(1 for status in statuses.values() if status == "feasible")
    return {"workers": workers, "plans": plans, "elapsed_s": elapsed_s, "feasible": feasible}


def percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, round(fraction * (len(ordered) - 1))))
    return ordered[index]


def latency(requests: int, data_dir: Path) -> dict[str, Any]:
    with service(2, data_dir, "latency") as client:
        busy = [
            client.post("/v1/plans", json=request(500, 50_000, s)).json()["id"] for s in range(3)
        ]
        deadline = time.monotonic() + 60
        while sum(client.get(f"/v1/plans/{p}").json()["status"] == "running" for p in busy) < 2:
            if time.monotonic() > deadline:
                raise RuntimeError("two plans never ran at once")
            time.sleep(0.05)
        timings: dict[str, list[float]] = {"GET /healthz": [], "GET /v1/plans/{id}": []}
        running = 0
        for index in range(requests):
            for label, path in (
                ("GET /healthz", "/healthz"),
                ("GET /v1/plans/{id}", f"/v1/plans/{busy[0]}"),
            ):
                started = time.perf_counter()
                response = client.get(path)
                timings[label].append((time.perf_counter() - started) * 1000.0)
                if response.status_code != 200:
                    raise RuntimeError(f"{path}: {response.status_code}")
            if index % 50 == 0:
                running = sum(
                    client.get(f"/v1/plans/{p}").json()["status"] == "running" for p in busy
                )
                if running < 2:
                    raise RuntimeError("fewer than two plans running during the load")
        for plan_id in busy:
            client.delete(f"/v1/plans/{plan_id}")
    return {"timings": timings, "running": running}


def table(results: list[dict[str, Any]], load: dict[str, Any], plans: int, requests: int) -> str:
    lines = [
        f"Service load benchmark, {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
        "",
        "Throughput: the issue's example request (ipso, 500 particles, 200 iterations, 20 nodes,"
        " synthetic 200 x 200 terrain, 2 threats; report, exports and plot included).",
        "",
        "| workers | plans | feasible | elapsed (s) | plans/minute |",
        "|---:|---:|---:|---:|---:|",
    ]
    for row in results:
        per_minute = 60.0 * row["plans"] / row["elapsed_s"]
        lines.append(
            f"| {row['workers']} | {row['plans']} | {row['feasible']} | "
            f"{row['elapsed_s']:.1f} | {per_minute:.1f} |"
        )
    lines += [
        "",
        f"Latency while 2 workers plan (both cores busy): {requests} sequential requests each,"
        " loopback, one client connection.",
        "",
        "| request | p50 (ms) | p95 (ms) | p99 (ms) | max (ms) |",
        "|---|---:|---:|---:|---:|",
    ]
    for label, values in load["timings"].items():
        lines.append(
            f"| {label} | {percentile(values, 0.5):.2f} | {percentile(values, 0.95):.2f} | "
            f"{percentile(values, 0.99):.2f} | {max(values):.2f} |"
        )
    command = f"bench/service_load.py --plans {plans} --requests {requests}"
    lines += ["", f"Command: `.venv/bin/python {command}`"]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=12, help="plans per worker count")
    parser.add_argument("--requests", type=int, default=400, help="latency requests per route")
    parser.add_argument("--out", type=Path, default=REPO / "bench" / "RESULTS_service.md")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="gcs-bench-") as folder:
        data_dir = Path(folder)
        results = [throughput(workers, args.plans, data_dir) for workers in (1, 2)]
        load = latency(args.requests, data_dir)
    text = table(results, load, args.plans, args.requests)
    print(text)
    args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
