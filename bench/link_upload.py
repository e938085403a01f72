"""Upload success rate and time: our uploader beside MAVProxy, over the same lossy links.

Peers: the mock autopilot (ardupilot and px4 profiles, loss injected by the mock in both
directions) and MAVSDK's MissionRawServer (loss from `lossy_relay.LossyRelay`, both directions).
Every run goes through the relay, which times the upload on the wire: from the first
MISSION_COUNT to the moment the vehicle stored the mission (mock) or reported it (MAVSDK).
"ours total" adds our read-back verification. Success = the vehicle holds the file's items
(lat/lon within 1 degE7: MAVProxy encodes with int()). MAVProxy runs until the vehicle has the
mission or the mission traffic stopped for 3 s (it never re-sends MISSION_COUNT).

    .venv/bin/python bench/link_upload.py [--runs-scale 1.0] [--workers 6] [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lossy_relay import LossyRelay

from mission.formats import write_waypoints
from mission.items import Frame, MissionItem
from mission.link import MissionLinkError, connect
from mission.link.compare import item_differences
from mission.mock import MockAutopilot

SIZES = (10, 32, 100, 300)
LOSSES = (0.0, 0.1, 0.2, 0.3)
PEERS = ("mock-ardupilot", "mock-px4", "mavsdk")
RUNS = {10: 8, 32: 4, 100: 2, 300: 1}
MAVPROXY = Path(sys.executable).parent / "mavproxy.py"
Check = Callable[[list[MissionItem]], bool]


@dataclass
class Run:
    ok: bool
    upload_s: float | None
    total_s: float | None = None


def mission(n: int) -> list[MissionItem]:
    home = MissionItem.home(-35.363262, 149.165237, 584.0)
    wps = [
        MissionItem.waypoint(
            -35.36 + 1.234567e-4 * i,
            149.16 + 7.654321e-5 * i,
            30.0 + i % 7,
            Frame.GLOBAL_RELATIVE_ALT,
        )
        for i in range(n - 1)
    ]
    return [item.with_seq(seq) for seq, item in enumerate([home, *wps])]


def matches(sent: list[MissionItem], held: list[MissionItem]) -> bool:
    if len(sent) != len(held):
        return False
    for a, b in zip(sent, held, strict=True):
        if abs(a.x - b.x) > 1 or abs(a.y - b.y) > 1:
            return False
        if [d for d in item_differences(a, b) if not d.startswith(("x ", "y "))]:
            return False
    return True


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextmanager
def mock_peer(profile: str, loss: float, seed: int) -> Iterator[tuple[int, Callable[[], Any]]]:
    """(vehicle port, () -> (held items, stored time))."""
    with MockAutopilot("udpin:127.0.0.1:0", profile=profile, loss=loss, seed=seed) as autopilot:
        yield autopilot.address[1], lambda: (autopilot.mission(), autopilot.last_stored_s)


@contextmanager
def mavsdk_peer() -> Iterator[tuple[int, Callable[[], Any]]]:
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer

    port = free_udp_port()
    state: dict[str, Any] = {"items": [], "at": None}
    lock = threading.Lock()

    def on_mission(result: Any, plan: Any, user_data: Any) -> None:
        got = [
            MissionItem(seq=i.seq, frame=i.frame, command=i.command, current=i.current,
                        autocontinue=i.autocontinue, param1=i.param1, param2=i.param2,
                        param3=i.param3, param4=i.param4, x=i.x, y=i.y, z=i.z)
            for i in plan.mission_items
        ]  # fmt: skip
        with lock:
            if result.name == "SUCCESS" and state["at"] is None:
                state.update(items=got, at=time.monotonic())

    def held() -> tuple[list[MissionItem], float | None]:
        with lock:
            return list(state["items"]), state["at"]

    cfg = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
    with Mavsdk(cfg) as instance:
        instance.add_any_connection(f"udpin://127.0.0.1:{port}")
        server = MissionRawServer(instance.server_component())
        server.subscribe_incoming_mission(on_mission)
        yield port, held


def run_ours(relay: LossyRelay, items: list[MissionItem], held: Callable[[], Any]) -> Run:
    started = time.monotonic()
    try:
        with connect(f"udpout:127.0.0.1:{relay.port}", heartbeat_timeout_s=15.0) as client:
            began = time.monotonic()
            result = client.upload(items)
            total_s = time.monotonic() - began
    except MissionLinkError:
        return Run(False, None)
    got, at = held()
    deadline = time.monotonic() + 2.0  # MAVSDK reports the mission just after its ACK
    while not matches(items, got) and time.monotonic() < deadline:
        time.sleep(0.02)
        got, at = held()
    ok = result.verified and matches(items, got)
    count_s = relay.first_count_s or started
    return Run(ok, (at - count_s) if at is not None else None, total_s)


def run_mavproxy(
    relay: LossyRelay, items: list[MissionItem], held: Callable[[], Any], folder: Path
) -> Run:
    path = folder / f"m{relay.port}.waypoints"
    path.write_text(write_waypoints(items))
    cap_s = 20 + len(items)
    command = [
        sys.executable, str(MAVPROXY), f"--master=udpout:127.0.0.1:{relay.port}", "--no-state",
        "--non-interactive", "--mav20", "--target-system", "1", "--target-component", "1",
        "--cmd", f"set requireexit True; wp load {path}; repeat add {cap_s} exit",
    ]  # fmt: skip
    proc = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=folder
    )
    deadline = time.monotonic() + cap_s + 30
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            got, at = held()
            if at is not None and matches(items, got):
                break
            if relay.first_count_s is not None and relay.quiet_for_s() > 3.0:
                break
            time.sleep(0.05)
    finally:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    got, at = held()
    ok = at is not None and matches(items, got)
    upload_s = (at - relay.first_count_s) if ok and relay.first_count_s is not None else None
    return Run(ok, upload_s)


def one_run(peer: str, size: int, loss: float, uploader: str, seed: int, folder: Path) -> Run:
    items = mission(size)
    if peer == "mavsdk":
        vehicle = mavsdk_peer()
        relay_loss = loss
    else:
        vehicle = mock_peer(peer.removeprefix("mock-"), loss, seed)
        relay_loss = 0.0
    with vehicle as (port, held), LossyRelay(port, relay_loss, seed) as relay:
        if uploader == "ours":
            return run_ours(relay, items, held)
        return run_mavproxy(relay, items, held, folder)


def median(values: list[float | None]) -> str:
    real = [v for v in values if v is not None]
    return f"{statistics.median(real):.3f}" if real else "-"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs-scale", type=float, default=1.0)
    parser.add_argument("--workers", type=int, default=6)
    parser.add_argument("--quick", action="store_true", help="10 items, 0 and 30 %% loss only")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args()
    sizes, losses = ((10,), (0.0, 0.3)) if args.quick else (SIZES, LOSSES)
    jobs = []
    for peer in PEERS:
        for size in sizes:
            for loss in losses:
                runs = max(1, round(RUNS[size] * args.runs_scale))
                for uploader in ("ours", "mavproxy"):
                    for index in range(runs):
                        jobs.append((peer, size, loss, uploader, 1000 * index + size))
    started = time.monotonic()
    results: dict[tuple[str, int, float, str, int], Run] = {}
    clean = [job for job in jobs if job[2] == 0.0]  # timed one at a time: CPU-bound
    lossy = [job for job in jobs if job[2] > 0.0]  # timed by the vehicle's timers: in parallel
    lossy.sort(key=lambda job: (-job[1], -job[2]))  # the longest first, for a shorter wall time
    with tempfile.TemporaryDirectory() as tmp:
        for batch, workers in ((clean, 1), (lossy, args.workers)):
            with ThreadPoolExecutor(workers) as pool:
                futures = {job: pool.submit(one_run, *job, Path(tmp)) for job in batch}
                for job, future in futures.items():
                    results[job] = future.result()
                    elapsed_s = time.monotonic() - started
                    print(f"[{elapsed_s:5.0f} s] {len(results)}/{len(jobs)} {job[:4]}",
                          file=sys.stderr, flush=True)  # fmt: skip
    elapsed_s = time.monotonic() - started
    lines = [
        f"Machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}; {len(jobs)} runs in "
        f"{elapsed_s:.0f} s (0 % loss one at a time, lossy runs {args.workers} at a time).",
        "",
        "| peer | items | loss | ours ok | ours upload s (median) | ours total s with read-back "
        "| MAVProxy ok | MAVProxy upload s (median) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for peer in PEERS:
        for size in sizes:
            for loss in losses:
                cell = [(job, r) for job, r in results.items() if job[:3] == (peer, size, loss)]
                ours = [r for job, r in cell if job[3] == "ours"]
                mpx = [r for job, r in cell if job[3] == "mavproxy"]
                lines.append(
                    f"| {peer} | {size} | {loss:.0%} | {sum(r.ok for r in ours)}/{len(ours)} "
                    f"| {median([r.upload_s for r in ours])} "
                    f"| {median([r.total_s for r in ours if r.ok])} "
                    f"| {sum(r.ok for r in mpx)}/{len(mpx)} | {median([r.upload_s for r in mpx])} |"
                )
    table = "\n".join(lines) + "\n"
    if args.out is not None:
        args.out.write_text(table)
    sys.stdout.write(table)
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
