"""The SQLite database: one file in WAL mode, a short-lived connection per unit of work.

Short-lived connections keep every thread (request threads, the progress pump, upload threads) on
its own connection without sharing state; WAL lets readers proceed while a writer commits.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path

BUSY_TIMEOUT_S = 10.0

SCHEMA = """
CREATE TABLE IF NOT EXISTS terrains (
    id TEXT PRIMARY KEY,
    created_at TEXT NOT NULL,
    filename TEXT NOT NULL,
    cell_size_m REAL,
    rows INTEGER NOT NULL,
    cols INTEGER NOT NULL,
    cell_x_m REAL NOT NULL,
    cell_y_m REAL NOT NULL,
    min_m REAL NOT NULL,
    max_m REAL NOT NULL,
    data BLOB NOT NULL
);
CREATE TABLE IF NOT EXISTS plans (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    created_at TEXT NOT NULL,
    updated_at TEXT NOT NULL,
    status TEXT NOT NULL,
    request_json TEXT NOT NULL,
    progress_iteration INTEGER NOT NULL DEFAULT 0,
    progress_of INTEGER NOT NULL DEFAULT 0,
    progress_best_cost REAL,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    report_json TEXT,
    error TEXT
);
CREATE INDEX IF NOT EXISTS plans_status ON plans(status);
CREATE TABLE IF NOT EXISTS plan_artifacts (
    plan_id TEXT NOT NULL REFERENCES plans(id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    content BLOB NOT NULL,
    PRIMARY KEY (plan_id, name)
);
CREATE TABLE IF NOT EXISTS uploads (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    plan_id TEXT NOT NULL REFERENCES plans(id) ON DELETE CASCADE,
    vehicle TEXT NOT NULL,
    created_at TEXT NOT NULL,
    updated_at TEXT NOT NULL,
    status TEXT NOT NULL,
    ack_code INTEGER,
    ack_name TEXT,
    timed_out INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    items_sent INTEGER,
    readback_json TEXT
);
"""


def utc_now_iso() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


class Database:
    """The service's SQLite file. `create_schema()` once, then `connect()` per unit of work."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def create_schema(self) -> None:
        """Create the folder, the tables and switch the file to WAL (a persistent setting)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.connect() as conn:
            conn.execute("PRAGMA journal_mode=WAL")
            conn.executescript(SCHEMA)

    @contextmanager
    def connect(self) -> Iterator[sqlite3.Connection]:
        """A connection that commits when the block ends without an error, rolls back otherwise."""
        conn = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_S)
        try:
            conn.row_factory = sqlite3.Row
            conn.execute("PRAGMA foreign_keys=ON")
            conn.execute("PRAGMA synchronous=NORMAL")
            with conn:
                yield conn
        finally:
            conn.close()

    def journal_mode(self) -> str:
        with self.connect() as conn:
            return str(conn.execute("PRAGMA journal_mode").fetchone()[0])

    def ping(self) -> bool:
        """True when the file opens and answers a query (readiness)."""
        try:
            with self.connect() as conn:
                conn.execute("SELECT count(*) FROM plans").fetchone()
        except sqlite3.Error:
            return False
        return True
