"""Uploaded DEMs: `POST /v1/terrains` (multipart `file`, optional `cell_size_m`), `GET` by id."""

from __future__ import annotations

import uuid
from typing import Annotated, BinaryIO

import numpy as np
from fastapi import APIRouter, File, Form, HTTPException, UploadFile, status

from gcs_planner.api.deps import ServiceDep, WriteAccess
from gcs_planner.api.errors import FieldError, field_error
from gcs_planner.api.models import ErrorMessage, TerrainPublic
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.storage.db import utc_now_iso
from gcs_planner.storage.terrains import TerrainRecord

router = APIRouter(prefix="/v1/terrains", tags=["terrains"])
CHUNK_BYTES = 1 << 20
_ERRORS: dict[int | str, dict[str, object]] = {
    401: {"model": ErrorMessage},
    413: {"model": ErrorMessage, "description": "the file or its grid exceeds a limit"},
}


def _read_bounded(stream: BinaryIO, max_bytes: int) -> bytes:
    chunks: list[bytes] = []
    size = 0
    while chunk := stream.read(CHUNK_BYTES):
        size += len(chunk)
        if size > max_bytes:
            raise HTTPException(
                status.HTTP_413_CONTENT_TOO_LARGE,
                f"the file exceeds the limit max_upload_bytes={max_bytes}",
            )
        chunks.append(chunk)
    return b"".join(chunks)


def _public(record: TerrainRecord) -> TerrainPublic:
    return TerrainPublic(
        id=record.id,
        created_at=record.created_at,
        filename=record.filename,
        rows=record.rows,
        cols=record.cols,
        cells=record.rows * record.cols,
        cell_x_m=record.cell_x_m,
        cell_y_m=record.cell_y_m,
        min_m=record.min_m,
        max_m=record.max_m,
    )


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=TerrainPublic,
    responses=_ERRORS,
    dependencies=[WriteAccess],
)
def create_terrain(
    service: ServiceDep,
    file: Annotated[UploadFile, File(description="GeoTIFF, SRTM .hgt, ESRI .asc or .npy")],
    cell_size_m: Annotated[
        float | None, Form(gt=0, le=100_000, description="cell size when the file has none")
    ] = None,
) -> TerrainPublic:
    from gcs_planner.terrain_io import read_terrain_bytes

    limits = service.settings
    data = _read_bounded(file.file, limits.max_upload_bytes)
    filename = (file.filename or "upload").rsplit("/", 1)[-1][:200] or "upload"
    try:
        terrain = read_terrain_bytes(data, filename, cell_size_m)
    except ScenarioError as exc:
        location = "cell_size_m" if "cell_size" in f"{exc.field} {exc.reason}" else "file"
        raise FieldError([field_error(("body", location), exc.reason)]) from None
    except ValueError as exc:
        raise FieldError([field_error(("body", "file"), str(exc))]) from None
    no_data = int(np.count_nonzero(~np.isfinite(terrain.elevation_m)))
    if no_data:
        reason = f"{no_data} of {terrain.rows * terrain.cols} cells are no-data or not finite"
        raise FieldError([field_error(("body", "file"), reason)])
    cells = terrain.rows * terrain.cols
    if cells > limits.max_grid_cells:
        raise HTTPException(
            status.HTTP_413_CONTENT_TOO_LARGE,
            f"the grid has {cells} cells, over the limit max_grid_cells={limits.max_grid_cells}",
        )
    record = TerrainRecord(
        id=uuid.uuid4().hex,
        created_at=utc_now_iso(),
        filename=filename,
        cell_size_m=cell_size_m,
        rows=terrain.rows,
        cols=terrain.cols,
        cell_x_m=terrain.cell_x_m,
        cell_y_m=terrain.cell_y_m,
        min_m=float(terrain.min_m),
        max_m=float(terrain.max_m),
    )
    service.terrains.create(record, data)
    return _public(record)


@router.get("/{terrain_id}", response_model=TerrainPublic, responses={404: {"model": ErrorMessage}})
def get_terrain(terrain_id: str, service: ServiceDep) -> TerrainPublic:
    record = service.terrains.get(terrain_id)
    if record is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no terrain {terrain_id!r}")
    return _public(record)
