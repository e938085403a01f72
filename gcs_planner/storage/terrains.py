"""Uploaded terrains: the original file bytes plus the grid summary, so workers re-read them."""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass

from gcs_planner.storage.db import Database, utc_now_iso


@dataclass(frozen=True)
class TerrainRecord:
    id: str
    created_at: str
    filename: str
    cell_size_m: float | None
    rows: int
    cols: int
    cell_x_m: float
    cell_y_m: float
    min_m: float
    max_m: float


@dataclass(frozen=True)
class TerrainFile:
    filename: str
    cell_size_m: float | None
    data: bytes


class TerrainRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, record: TerrainRecord, data: bytes) -> None:
        with self.db.connect() as conn:
            conn.execute(
                "INSERT INTO terrains (id, created_at, filename, cell_size_m, rows, cols,"
                " cell_x_m, cell_y_m, min_m, max_m, data) VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                (
                    record.id,
                    record.created_at or utc_now_iso(),
                    record.filename,
                    record.cell_size_m,
                    record.rows,
                    record.cols,
                    record.cell_x_m,
                    record.cell_y_m,
                    record.min_m,
                    record.max_m,
                    data,
                ),
            )

    def get(self, terrain_id: str) -> TerrainRecord | None:
        with self.db.connect() as conn:
            row = conn.execute(
                "SELECT id, created_at, filename, cell_size_m, rows, cols, cell_x_m, cell_y_m,"
                " min_m, max_m FROM terrains WHERE id = ?",
                (terrain_id,),
            ).fetchone()
        return None if row is None else _record(row)

    def file(self, terrain_id: str) -> TerrainFile | None:
        with self.db.connect() as conn:
            row = conn.execute(
                "SELECT filename, cell_size_m, data FROM terrains WHERE id = ?", (terrain_id,)
            ).fetchone()
        if row is None:
            return None
        return TerrainFile(row["filename"], row["cell_size_m"], bytes(row["data"]))


def _record(row: sqlite3.Row) -> TerrainRecord:
    return TerrainRecord(
        id=row["id"],
        created_at=row["created_at"],
        filename=row["filename"],
        cell_size_m=row["cell_size_m"],
        rows=int(row["rows"]),
        cols=int(row["cols"]),
        cell_x_m=float(row["cell_x_m"]),
        cell_y_m=float(row["cell_y_m"]),
        min_m=float(row["min_m"]),
        max_m=float(row["max_m"]),
    )
