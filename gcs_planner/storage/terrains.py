"""Uploaded terrains: the original file bytes plus the grid summary, so workers re-read them."""

from __future__ import annotations

from dataclasses import dataclass

import sqlalchemy as sa
from sqlalchemy.engine import RowMapping

from gcs_planner.storage.db import Database, utc_now_iso
from gcs_planner.storage.schema import terrains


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


SUMMARY_COLUMNS = [column for column in terrains.c if column.name != "data"]


class TerrainRepository:
    def __init__(self, db: Database) -> None:
        self.db = db

    def create(self, record: TerrainRecord, data: bytes) -> None:
        with self.db.connect() as conn:
            conn.execute(
                terrains.insert().values(
                    id=record.id,
                    created_at=record.created_at or utc_now_iso(),
                    filename=record.filename,
                    cell_size_m=record.cell_size_m,
                    rows=record.rows,
                    cols=record.cols,
                    cell_x_m=record.cell_x_m,
                    cell_y_m=record.cell_y_m,
                    min_m=record.min_m,
                    max_m=record.max_m,
                    data=data,
                )
            )

    def get(self, terrain_id: str) -> TerrainRecord | None:
        query = sa.select(*SUMMARY_COLUMNS).where(terrains.c.id == terrain_id)
        with self.db.connect() as conn:
            row = conn.execute(query).mappings().first()
        return None if row is None else _record(row)

    def file(self, terrain_id: str) -> TerrainFile | None:
        query = sa.select(terrains.c.filename, terrains.c.cell_size_m).where(
            terrains.c.id == terrain_id
        )
        with self.db.connect() as conn:
            row = conn.execute(query).first()
        if row is None:
            return None
        data = self.db.fetch_blob(sa.select(terrains.c.data).where(terrains.c.id == terrain_id))
        if data is None:  # deleted in between
            return None
        return TerrainFile(row.filename, row.cell_size_m, data)


def _record(row: RowMapping) -> TerrainRecord:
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
