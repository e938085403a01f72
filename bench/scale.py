"""Scale-out benchmark: the embedded pool against Celery workers on Redis, on the same plans.

For 1 and 2 workers, each mode runs against a fresh PostgreSQL database (so the two differ only
in how a plan reaches a worker and how its events come back):
- `embedded`: `gcs-planner serve --workers N`;
- `celery`: `gcs-planner serve` with GCS_PLANNER_BROKER_URL, and N `gcs-planner worker
  --concurrency 1` processes.

Measured from this process over loopback HTTP, each plan followed by its SSE stream:
1. per-plan latency with the service idle (plans one after another, POST to the final event):
   the distributed path's overhead per plan is its p50 minus the embedded p50;
2. a burst of `--plans` plans posted at once: plans per minute, queue wait (202 to the `running`
   event) p50/p99, and the p99 of GET /healthz and GET /v1/plans/{id} sent meanwhile;
3. database transactions (pg_stat_database) and Redis commands (INFO commandstats) per plan in
   the idle phase (each plan followed by one SSE client); and from a pgbench and a
   redis-benchmark run on this machine, how many worker machines like this one (2 workers) one
   PostgreSQL and one Redis carry.

    .venv/bin/python bench/scale.py [--plans 24] [--sequential 8] [--quick]

The Redis command count is the whole server's: run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import psycopg
import redis
from service_load import (  # bench/ on sys.path
    FINAL,
    free_port,
    percentile,
    request,
    stop_process,
    wait_ready,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository, for tests.services
from tests import services

REPO = Path(__file__).resolve().parents[1]
PARTICLES, ITERATIONS = 60, 40  # small plans: the queue path, not the optimiser, is measured
WAIT_S = 600.0
MACHINE_WORKERS = 2  # a worker machine like this one: 2 cores, 2 workers


@dataclass
class PlanTiming:
    posted_s: float
    running_s: float | None = None
    final_s: float | None = None
    status: str | None = None


@dataclass
class Deployment:
    client: httpx.Client
    database: str
    prefix: str | None
    processes: list[subprocess.Popen[bytes]] = field(default_factory=list)


def _start(argv: list[str], env: dict[str, str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "gcs_planner", *argv],
        cwd=REPO,
        env=env,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


@contextmanager
def deployment(mode: str, workers: int, pg_prefix: str) -> Iterator[Deployment]:
    database = services.create_database(pg_prefix)
    prefix = f"bench-scale-{uuid.uuid4().hex[:8]}" if mode == "celery" else None
    env = {
        **os.environ,
        "GCS_PLANNER_DATABASE_URL": database,
        "GCS_PLANNER_MAX_CONCURRENT_JOBS": "1000",
    }
    if prefix is not None:
        env |= {"GCS_PLANNER_BROKER_URL": services.redis_url(), "GCS_PLANNER_REDIS_PREFIX": prefix}
    port = free_port()
    serve = ["serve", "--port", str(port), "--log-level", "warning"]
    if mode == "embedded":
        serve += ["--workers", str(workers)]
    with ExitStack() as stack:
        if prefix is not None:  # registered first: runs last, after every process has stopped
            stack.callback(services.delete_redis_keys, prefix)
        processes = [_start(serve, env)]
        if mode == "celery":
            processes += [_start(["worker", "--concurrency", "1"], env) for _ in range(workers)]
        for process in processes:
            stack.callback(stop_process, process)
        client = stack.enter_context(
            httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30.0)
        )
        wait_ready(client, processes[0])
        yield Deployment(client, database, prefix, processes)


def _follow(base_url: str, plan_id: str, timing: PlanTiming) -> None:
    """Record when the plan's SSE stream says running, and when it ends."""
    with (
        httpx.Client(base_url=base_url, timeout=WAIT_S) as client,
        client.stream("GET", f"/v1/plans/{plan_id}/events") as stream,
    ):
        for line in stream.iter_lines():
            match = re.match(r'^data: .*"status":\s*"(\w+)"', line)
            if match is None:
                continue
            status = match.group(1)
            now_s = time.perf_counter()
            if status == "running" and timing.running_s is None:
                timing.running_s = now_s
            if status in FINAL:
                timing.final_s, timing.status = now_s, status
                if timing.running_s is None:  # it ran between two events: no wait seen
                    timing.running_s = now_s
                return


def _post(deploy: Deployment, seed: int) -> tuple[str, PlanTiming, threading.Thread]:
    posted_s = time.perf_counter()
    answer = deploy.client.post("/v1/plans", json=request(PARTICLES, ITERATIONS, seed))
    answer.raise_for_status()
    plan_id = str(answer.json()["id"])
    timing = PlanTiming(posted_s)
    follower = threading.Thread(
        target=_follow, args=(str(deploy.client.base_url), plan_id, timing), daemon=True
    )
    follower.start()
    return plan_id, timing, follower


def sequential_latency(deploy: Deployment, plans: int) -> tuple[list[float], list[float]]:
    """POST to the `running` event, and POST to the final event, one plan at a time (after
    one warm-up plan)."""
    to_running, to_final = [], []
    for seed in range(plans + 1):
        _, timing, follower = _post(deploy, 1000 + seed)
        follower.join(WAIT_S)
        if seed > 0 and timing.final_s is not None and timing.running_s is not None:
            to_running.append(timing.running_s - timing.posted_s)
            to_final.append(timing.final_s - timing.posted_s)
    return to_running, to_final


def _api_latencies(deploy: Deployment, plan_id: str, stop: threading.Event) -> list[float]:
    latencies: list[float] = []
    paths = ("/healthz", f"/v1/plans/{plan_id}")
    with httpx.Client(base_url=str(deploy.client.base_url), timeout=30.0) as client:
        while not stop.is_set():
            for path in paths:
                started = time.perf_counter()
                client.get(path).raise_for_status()
                latencies.append(time.perf_counter() - started)
    return latencies


def _pg_commits(database: str) -> int:
    url = database.replace("postgresql+psycopg://", "postgresql://")
    with psycopg.connect(url) as conn:
        row = conn.execute(
            "SELECT xact_commit FROM pg_stat_database WHERE datname = current_database()"
        ).fetchone()
    return int(row[0]) if row is not None else 0


def _redis_calls() -> int:
    client = redis.Redis.from_url(services.redis_url())
    try:
        stats: dict[str, Any] = client.info("commandstats")
    finally:
        client.close()
    return sum(int(entry["calls"]) for entry in stats.values())


def burst(deploy: Deployment, plans: int) -> dict[str, Any]:
    started_s = time.perf_counter()
    posted = [_post(deploy, seed) for seed in range(plans)]
    stop = threading.Event()
    api: list[float] = []
    prober = threading.Thread(
        target=lambda: api.extend(_api_latencies(deploy, posted[0][0], stop)), daemon=True
    )
    prober.start()
    for _, _, follower in posted:
        follower.join(WAIT_S)
    stop.set()
    prober.join(60)
    timings = [timing for _, timing, _ in posted]
    finals = [t.final_s for t in timings if t.final_s is not None]
    waits = [t.running_s - t.posted_s for t in timings if t.running_s is not None]
    return {
        "plans_per_min": 60.0 * len(finals) / (max(finals) - started_s),
        "ended": sum(1 for t in timings if t.status in FINAL),
        "wait_p50_s": percentile(waits, 0.5),
        "wait_p99_s": percentile(waits, 0.99),
        "api_p99_ms": 1000 * percentile(api, 0.99),
        "api_requests": len(api),
    }


def operations_per_plan(deploy: Deployment, plans: int) -> dict[str, Any]:
    """The idle phase, counted: database transactions and Redis commands per plan (each plan
    followed by one SSE client, as the burst's are; no other requests)."""
    commits_before, calls_before = _pg_commits(deploy.database), _redis_calls()
    to_running, to_final = sequential_latency(deploy, plans)
    time.sleep(1.0)  # the statistics collector flushes about once a second
    commits = _pg_commits(deploy.database) - commits_before
    calls = _redis_calls() - calls_before
    return {
        "idle_running_p50_s": percentile(to_running, 0.5),
        "idle_p50_s": percentile(to_final, 0.5),
        "db_tx_per_plan": commits / (plans + 1),
        "redis_cmds_per_plan": calls / (plans + 1),
    }


def pg_capacity_tps(pg_prefix: str, seconds: int) -> float:
    """Read-write transactions per second of the local PostgreSQL (pgbench -N, 8 clients)."""
    url = services.create_database(pg_prefix).replace("postgresql+psycopg://", "postgresql://")
    subprocess.run(["pgbench", "-i", "-q", "-s", "2", url], check=True, capture_output=True)
    out = subprocess.run(
        ["pgbench", "-N", "-c", "8", "-j", "2", "-T", str(seconds), url],
        check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    match = re.search(r"tps = ([\d.]+)", out)
    return float(match.group(1)) if match else float("nan")


def redis_capacity_ops() -> float:
    """Commands per second of the local Redis (redis-benchmark, the commands the queue uses)."""
    host, port = "127.0.0.1", "6379"
    out = subprocess.run(
        ["redis-benchmark", "-h", host, "-p", port, "-q", "-n", "50000",
         "-t", "set,get,lpush,rpop,incr"],
        check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    client = redis.Redis.from_url(services.redis_url())
    try:  # the keys redis-benchmark leaves behind
        client.delete("key:__rand_int__", "counter:__rand_int__", "mylist")
    finally:
        client.close()
    rates = [float(r) for r in re.findall(r"([\d.]+) requests per second", out)]
    return sum(rates) / len(rates) if rates else float("nan")


def table(rows: list[dict[str, Any]], overhead: dict[int, float]) -> str:
    lines = [
        "| mode | workers | plans/min | queue wait p50 / p99 (ms) | idle: to running / to end "
        "p50 (ms) "
        "| API p99 busy (ms) | DB tx / plan | Redis cmds / plan |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['mode']} | {row['workers']} | {row['plans_per_min']:.1f} "
            f"| {1000 * row['wait_p50_s']:.0f} / {1000 * row['wait_p99_s']:.0f} "
            f"| {1000 * row['idle_running_p50_s']:.0f} / {1000 * row['idle_p50_s']:.0f} "
            f"| {row['api_p99_ms']:.1f} "
            f"| {row['db_tx_per_plan']:.1f} | {row['redis_cmds_per_plan']:.1f} |"
        )
    lines.append("")
    for workers, extra_s in overhead.items():
        lines.append(f"- {workers} worker(s): Celery adds {1000 * extra_s:+.0f} ms per plan "
                     "(idle p50, celery minus embedded; target <= 50 ms)")  # fmt: skip
    return "\n".join(lines)


def capacity(rows: list[dict[str, Any]], pg_tps: float, redis_ops: float) -> str:
    celery = [row for row in rows if row["mode"] == "celery" and row["workers"] == 2]
    if not celery:
        return ""
    row = celery[0]
    plans_s = MACHINE_WORKERS * row["plans_per_min"] / 60.0 / row["workers"]
    pg_machines = pg_tps / (row["db_tx_per_plan"] * plans_s)
    redis_machines = redis_ops / (row["redis_cmds_per_plan"] * plans_s)
    return (
        f"- On paper, at these plans ({plans_s:.2f} plans/s per worker machine of "
        f"{MACHINE_WORKERS} workers): PostgreSQL ({pg_tps:.0f} tx/s, pgbench -N) carries about "
        f"{pg_machines:.0f} machines; Redis ({redis_ops:.0f} cmds/s, redis-benchmark) about "
        f"{redis_machines:.0f}. Longer plans (the product's default budget runs about 100x "
        "longer) divide the load per second, so these are the lower bounds."
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=24, help="plans in each burst")
    parser.add_argument("--sequential", type=int, default=12, help="plans timed one at a time")
    parser.add_argument("--quick", action="store_true", help="6 plans, 6 sequential, 1 worker")
    args = parser.parse_args()
    plans, sequential = (6, 6) if args.quick else (args.plans, args.sequential)
    worker_counts = (1,) if args.quick else (1, 2)
    pg_prefix = services.new_prefix()
    rows: list[dict[str, Any]] = []
    try:
        for workers in worker_counts:
            for mode in ("embedded", "celery"):
                with deployment(mode, workers, pg_prefix) as deploy:
                    idle = operations_per_plan(deploy, sequential)
                    result = burst(deploy, plans)
                rows.append({"mode": mode, "workers": workers, **idle, **result})
                print(f"{mode} x{workers}: {result}", file=sys.stderr)
        pg_tps = pg_capacity_tps(pg_prefix, 5 if args.quick else 15)
    finally:
        services.drop_databases(pg_prefix)
    redis_ops = redis_capacity_ops()
    by_mode = {(row["mode"], row["workers"]): row for row in rows}
    overhead = {
        w: by_mode[("celery", w)]["idle_p50_s"] - by_mode[("embedded", w)]["idle_p50_s"]
        for w in worker_counts
    }
    print(f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; {plans} plans a burst ({PARTICLES} particles x "
          f"{ITERATIONS} iterations), {sequential} timed one at a time.\n")  # fmt: skip
    print(table(rows, overhead))
    print(capacity(rows, pg_tps, redis_ops))
    return 0


if __name__ == "__main__":
    sys.exit(main())
