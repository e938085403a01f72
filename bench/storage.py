"""Large blobs through the storage layer: a 4 M-cell terrain (`.npy`, float64, 32 MB) stored and
read back on SQLite (WAL file) and PostgreSQL (bytea), plus a 2 MB artifact, median of N runs.

    .venv/bin/python bench/storage.py [--runs 5] [--cells 4000000] [--postgres URL]

PostgreSQL defaults to GCS_PLANNER_TEST_POSTGRES_URL or postgresql+psycopg://postgres@127.0.0.1/test;
the bench creates its own database there and drops it at the end.
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import statistics
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.db import Database
from gcs_planner.storage.plans import PlanRepository
from gcs_planner.storage.terrains import TerrainRecord, TerrainRepository
from tests import services


def npy_bytes(cells: int) -> bytes:
    side = round(cells**0.5)
    grid = np.random.default_rng(1).normal(300.0, 50.0, size=(side, side))
    buffer = io.BytesIO()
    np.save(buffer, grid)
    return buffer.getvalue()


def median_ms(action: Callable[[], object], runs: int) -> float:
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        action()
        times.append((time.perf_counter() - started) * 1000.0)
    return statistics.median(times)


def measure(name: str, target: str, data: bytes, runs: int) -> list[str]:
    db = Database(target)
    db.create_schema()
    terrains, plans = TerrainRepository(db), PlanRepository(db)

    stored_ids: list[str] = []

    def store() -> None:
        stored_ids.append(uuid.uuid4().hex)
        record = TerrainRecord(stored_ids[-1], "", "big.npy", 5.0, 1, 1, 5.0, 5.0, 0.0, 1.0)
        terrains.create(record, data)

    store_ms = median_ms(store, runs)

    def load() -> None:
        stored = terrains.file(stored_ids[-1])
        assert stored is not None and stored.data == data

    load_ms = median_ms(load, runs)
    artifact = data[: 2 << 20]

    def finish_plan() -> None:
        plan_id = uuid.uuid4().hex
        plans.create(plan_id, {})
        plans.finish(plan_id, JobStatus.FEASIBLE, artifacts={"plot.png": artifact})
        assert plans.artifact(plan_id, "plot.png") == artifact

    artifact_ms = median_ms(finish_plan, runs)
    db.dispose()
    mb = len(data) / 1e6
    return [
        f"| {name} | {mb:.1f} | {store_ms:.0f} | {load_ms:.0f} | "
        f"{mb / (load_ms / 1000):.0f} | {artifact_ms:.0f} |"
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--cells", type=int, default=4_000_000)
    parser.add_argument("--postgres", default=None, help="admin URL of the PostgreSQL server")
    args = parser.parse_args()
    if args.postgres:
        os.environ[services.POSTGRES_URL_ENV] = args.postgres
    data = npy_bytes(args.cells)
    print(
        f"{args.cells} cells, {len(data)} bytes, median of {args.runs}; {platform.node()}, "
        f"{os.cpu_count()} cpus\n"
    )
    print("| database | MB | store ms | read ms | read MB/s | 2 MB artifact write+read ms |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for line in measure("SQLite (WAL)", str(Path(folder) / "bench.sqlite"), data, args.runs):
            print(line, flush=True)
    reason = services.unreachable_reason()
    if reason is not None:
        print(f"| PostgreSQL | skipped: {reason} |")
        return 0
    prefix = services.new_prefix()
    try:
        url = services.create_database(prefix)
        for line in measure("PostgreSQL (bytea)", url, data, args.runs):
            print(line, flush=True)
    finally:
        services.drop_databases(prefix)
    return 0


if __name__ == "__main__":
    sys.exit(main())
