"""Uploaded DEMs: `POST /v1/terrains` (multipart `file`, optional `cell_size_m`), `GET` by id.

The file is decoded in the service's isolated checker, never in the API process."""

from __future__ import annotations

from typing import Annotated, BinaryIO

from fastapi import APIRouter, File, Form, HTTPException, UploadFile, status

from gcs_planner.api.deps import ServiceDep, WriteAccess
from gcs_planner.api.models import ErrorMessage, TerrainPublic
from gcs_planner.planning.scenario import MAX_CELL_SIZE_M, MIN_CELL_SIZE_M
from gcs_planner.storage.terrains import TerrainRecord

router = APIRouter(prefix="/v1/terrains", tags=["terrains"])
CHUNK_BYTES = 1 << 20
_ERRORS: dict[int | str, dict[str, object]] = {
    401: {"model": ErrorMessage},
    413: {"model": ErrorMessage, "description": "the file or its grid exceeds a limit"},
    503: {"model": ErrorMessage, "description": "the terrain decoder is busy: retry"},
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
        float | None,
        Form(
            ge=MIN_CELL_SIZE_M, le=MAX_CELL_SIZE_M, description="cell size when the file has none"
        ),
    ] = None,
) -> TerrainPublic:
    data = _read_bounded(file.file, service.settings.max_upload_bytes)
    filename = (file.filename or "upload").rsplit("/", 1)[-1][:200] or "upload"
    return _public(service.store_terrain(data, filename, cell_size_m))


@router.get("/{terrain_id}", response_model=TerrainPublic, responses={404: {"model": ErrorMessage}})
def get_terrain(terrain_id: str, service: ServiceDep) -> TerrainPublic:
    record = service.terrains.get(terrain_id)
    if record is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no terrain {terrain_id!r}")
    return _public(record)
