"""Admission under abuse: `GET /healthz` latency while oversized requests are being refused.

Starts `gcs-planner serve` in a subprocess on a free loopback port (its own temporary database,
an API token), then from this process, in background threads, keeps sending
- a 62 MB JSON plan body with a Content-Length (refused 413 from the headers),
- the same 62 MB streamed without a length (refused 413 once 2 MiB have arrived),
- the 62 MB body without the token (refused 401 from the headers),
- a TIFF bomb: a zlib-tiled GeoTIFF of 20000 x 20000 cells in about 1.6 MB (refused 413 from
  its header, in the isolated checker),
while the main thread sends `--requests` sequential `GET /healthz` and reports p50/p95/p99/max,
first with no load, then under it. Also: how long each refusal took, and the API process's peak
resident memory (VmHWM) before and after.

Usage: .venv/bin/python bench/admission_load.py [--requests 2000] [--out FILE]
Prints a markdown table and writes it to bench/RESULTS_admission.md (or --out).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

import httpx
import numpy as np
import tifffile
from service_load import stop_process, wait_ready  # bench/ is on sys.path when run as a script

REPO = Path(__file__).resolve().parents[1]
TOKEN = "bench-token"
BODY_BYTES = 62_000_000
BOMB_SIDE = 20_000
CHUNK = 1 << 20


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def tiff_bomb() -> bytes:
    tile = np.zeros((1024, 1024), dtype=np.float32)
    tiles = (tile for _ in range((-(-BOMB_SIDE // 1024)) ** 2))
    buffer = io.BytesIO()
    tifffile.imwrite(
        buffer,
        tiles,
        shape=(BOMB_SIDE, BOMB_SIDE),
        dtype=np.float32,
        tile=(1024, 1024),
        compression="zlib",
    )
    return buffer.getvalue()


def multipart(filename: str, content: bytes, boundary: str) -> bytes:
    return (
        (
            f'--{boundary}\r\nContent-Disposition: form-data; name="cell_size_m"\r\n\r\n5\r\n'
            f"--{boundary}\r\nContent-Disposition: form-data; "
            f'name="file"; filename="{filename}"\r\n'
            "Content-Type: application/octet-stream\r\n\r\n"
        ).encode()
        + content
        + f"\r\n--{boundary}--\r\n".encode()
    )


def send_and_answer(port: int, head: str, body: Iterator[bytes]) -> tuple[int, float]:
    """Send `head`, then the body chunk by chunk until the server answers; (status, seconds)."""
    started = time.perf_counter()
    with socket.create_connection(("127.0.0.1", port), timeout=60) as sock:
        sock.sendall(head.encode())
        answer = b""
        for chunk in body:
            if select.select([sock], [], [], 0)[0]:
                break
            try:
                sock.sendall(chunk)
            except (BrokenPipeError, ConnectionResetError):
                break
        while b"\r\n" not in answer:
            part = sock.recv(65536)
            if not part:
                break
            answer += part
    status = int(answer.split(b" ", 2)[1]) if answer else 0
    return status, time.perf_counter() - started


def chunks(total: int, chunked: bool) -> Iterator[bytes]:
    block = b" " * CHUNK
    sent = 0
    while sent < total:
        piece = block[: min(CHUNK, total - sent)]
        sent += len(piece)
        yield b"%x\r\n%s\r\n" % (len(piece), piece) if chunked else piece
    if chunked:
        yield b"0\r\n\r\n"


def abusers(port: int, bomb: bytes) -> dict[str, Callable[[], tuple[int, float]]]:
    auth = f"Authorization: Bearer {TOKEN}\r\n"
    plan_head = "POST /v1/plans HTTP/1.1\r\nHost: bench\r\nContent-Type: application/json\r\n"
    boundary = "benchboundary"
    upload = multipart("bomb.tif", bomb, boundary)
    upload_head = (
        f"POST /v1/terrains HTTP/1.1\r\nHost: bench\r\n{auth}"
        f"Content-Type: multipart/form-data; boundary={boundary}\r\n"
        f"Content-Length: {len(upload)}\r\n\r\n"
    )
    return {
        "62 MB JSON body, Content-Length": lambda: send_and_answer(
            port,
            f"{plan_head}{auth}Content-Length: {BODY_BYTES}\r\n\r\n",
            chunks(BODY_BYTES, False),
        ),
        "62 MB JSON body, chunked": lambda: send_and_answer(
            port, f"{plan_head}{auth}Transfer-Encoding: chunked\r\n\r\n", chunks(BODY_BYTES, True)
        ),
        "62 MB JSON body, no token": lambda: send_and_answer(
            port, f"{plan_head}Content-Length: {BODY_BYTES}\r\n\r\n", chunks(BODY_BYTES, False)
        ),
        f"TIFF bomb {BOMB_SIDE} x {BOMB_SIDE} ({len(bomb) / 1e6:.2f} MB)": lambda: send_and_answer(
            port, upload_head, iter([upload])
        ),
    }


def peak_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


@contextmanager
def service(data_dir: Path) -> Iterator[tuple[httpx.Client, int, int]]:
    port = free_port()
    env = {**os.environ, "GCS_PLANNER_API_TOKEN": TOKEN}
    command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(port)]
    command += ["--db", str(data_dir / "admission.sqlite3"), "--log-level", "warning"]
    process = subprocess.Popen(command, cwd=REPO, env=env, start_new_session=True)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30.0) as client:
            wait_ready(client, process)
            yield client, port, process.pid
    finally:
        stop_process(process)


def healthz_ms(client: httpx.Client, requests: int) -> list[float]:
    timings = []
    for _ in range(requests):
        started = time.perf_counter()
        response = client.get("/healthz")
        timings.append((time.perf_counter() - started) * 1000.0)
        if response.status_code != 200:
            raise RuntimeError(f"/healthz: {response.status_code}")
    return timings


def percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(fraction * (len(ordered) - 1))))]


def run(requests: int) -> dict[str, object]:
    bomb = tiff_bomb()
    with (
        tempfile.TemporaryDirectory(prefix="gcs-bench-") as folder,
        service(Path(folder)) as (
            client,
            port,
            pid,
        ),
    ):
        client.get("/healthz")
        quiet = healthz_ms(client, requests)
        rss_before = peak_rss_mb(pid)
        stop = threading.Event()
        refusals: dict[str, list[tuple[int, float]]] = {}

        def abuse(name: str, send: Callable[[], tuple[int, float]]) -> None:
            while not stop.is_set():
                refusals.setdefault(name, []).append(send())

        threads = [
            threading.Thread(target=abuse, args=item, daemon=True)
            for item in abusers(port, bomb).items()
        ]
        for thread in threads:
            thread.start()
        time.sleep(0.5)  # every abuser has a request in flight
        loaded = healthz_ms(client, requests)
        stop.set()
        for thread in threads:
            thread.join(timeout=120)
        rss_after = peak_rss_mb(pid)
    return {
        "quiet": quiet,
        "loaded": loaded,
        "refusals": refusals,
        "rss": (rss_before, rss_after),
    }


def table(result: dict[str, object], requests: int) -> str:
    quiet, loaded = result["quiet"], result["loaded"]
    refusals = result["refusals"]
    rss_before, rss_after = result["rss"]  # type: ignore[misc]
    assert isinstance(quiet, list) and isinstance(loaded, list) and isinstance(refusals, dict)
    lines = [
        f"Admission benchmark, {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}, "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
        "",
        f"`GET /healthz`, {requests} sequential requests on one connection, loopback:",
        "",
        "| load | p50 (ms) | p95 (ms) | p99 (ms) | max (ms) |",
        "|---|---:|---:|---:|---:|",
    ]
    for label, values in (("none", quiet), ("4 abusive clients (below)", loaded)):
        lines.append(
            f"| {label} | {percentile(values, 0.5):.2f} | {percentile(values, 0.95):.2f} | "
            f"{percentile(values, 0.99):.2f} | {max(values):.2f} |"
        )
    lines += [
        "",
        "Refusals sent meanwhile (each client in a loop, a new connection per request):",
        "",
        "| request | answers | status | p50 to answer (ms) | max (ms) |",
        "|---|---:|---|---:|---:|",
    ]
    for name, answers in refusals.items():
        statuses = ", ".join(str(s) for s in sorted({status for status, _ in answers}))
        times = [seconds * 1000.0 for _, seconds in answers]
        lines.append(
            f"| {name} | {len(answers)} | {statuses} | {percentile(times, 0.5):.1f} | "
            f"{max(times):.1f} |"
        )
    lines += [
        "",
        f"API process peak RSS (VmHWM): {rss_before:.0f} MB before the abuse, "
        f"{rss_after:.0f} MB after.",
        "",
        f"Command: `.venv/bin/python bench/admission_load.py --requests {requests}`",
    ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=2000, help="/healthz requests per phase")
    parser.add_argument("--out", type=Path, default=REPO / "bench" / "RESULTS_admission.md")
    parser.add_argument("--json", action="store_true", help="also print the raw timings")
    args = parser.parse_args()
    result = run(args.requests)
    text = table(result, args.requests)
    print(text)
    if args.json:
        print(json.dumps(result))
    args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
