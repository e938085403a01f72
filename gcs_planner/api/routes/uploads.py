"""Uploads of a plan's mission to a configured vehicle, and their outcome (without the vehicle's
connection string: configuration stays out of read routes, as in `/v1/vehicles`)."""

from __future__ import annotations

import uuid

from fastapi import APIRouter, HTTPException, status
from fastapi.responses import JSONResponse

from gcs_planner.api.deps import PlanDep, ServiceDep, WriteAccess
from gcs_planner.api.errors import FieldError, field_error
from gcs_planner.api.models import (
    ErrorMessage,
    Readback,
    UploadCreate,
    UploadCreated,
    UploadPart,
    UploadPublic,
)
from gcs_planner.api.vehicle_backend import VehicleOperationError
from gcs_planner.core.config import VehicleConfig
from gcs_planner.jobs.status import UploadStatus
from gcs_planner.jobs.upload_parts import PART_EXPORTS, PART_NAMES
from gcs_planner.jobs.uploads import redact_connection
from gcs_planner.storage.uploads import UploadRecord

router = APIRouter(prefix="/v1", tags=["uploads"])
WAYPOINTS = "mission.waypoints"
RETRY_AFTER_S = "5"


def _public(record: UploadRecord, vehicle: VehicleConfig | None) -> UploadPublic:
    error = record.error
    if error is not None and vehicle is not None:  # also for errors stored before redaction
        error = redact_connection(error, vehicle.url)
    return UploadPublic(
        id=record.id,
        plan_id=record.plan_id,
        vehicle=record.vehicle,
        status=record.status,
        created_at=record.created_at,
        updated_at=record.updated_at,
        ack_code=record.ack_code,
        ack_name=record.ack_name,
        timed_out=record.timed_out,
        error=error,
        readback=Readback.model_validate(record.readback) if record.readback else None,
        parts=_parts(record, vehicle),
    )


def _parts(record: UploadRecord, vehicle: VehicleConfig | None) -> list[UploadPart]:
    parts = []
    for raw in (record.readback or {}).get("parts", []):
        error = raw.get("error")
        if error is not None and vehicle is not None:
            raw = {**raw, "error": redact_connection(error, vehicle.url)}
        parts.append(UploadPart.model_validate(raw))
    return parts


def _part_texts(body: UploadCreate, record: PlanDep, service: ServiceDep) -> dict[str, str]:
    """Part name -> `.waypoints` text of the parts asked for (default: all the plan has), in
    upload order; a part the plan does not have is a field error naming `parts[i]`."""
    stored = {name: service.plans.artifact(record.id, PART_EXPORTS[name]) for name in PART_NAMES}
    present = [name for name in PART_NAMES if stored[name] is not None]
    wanted: list[str] = list(body.parts) if body.parts is not None else present
    missing = [(i, name) for i, name in enumerate(wanted) if stored[name] is None]
    if missing:
        raise FieldError(
            [
                field_error(("body", "parts", i), f"plan {record.id} has no {name} to upload")
                for i, name in missing
            ]
        )
    return {name: (stored[name] or b"").decode("utf-8") for name in PART_NAMES if name in wanted}


@router.post(
    "/plans/{plan_id}/uploads",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=UploadCreated,
    responses={
        401: {"model": ErrorMessage},
        404: {"model": ErrorMessage},
        409: {"model": ErrorMessage, "description": "the plan has no mission to upload"},
        422: {"description": "an unknown vehicle, or a part the plan does not have"},
        503: {"model": ErrorMessage, "description": "scale-out: the broker is unreachable"},
    },
    dependencies=[WriteAccess],
)
def create_upload(
    body: UploadCreate, record: PlanDep, service: ServiceDep
) -> UploadCreated | JSONResponse:
    vehicle = service.vehicles.get(body.vehicle)
    if vehicle is None:
        known = ", ".join(sorted(service.vehicles)) or "none"
        raise FieldError(
            [
                field_error(
                    ("body", "vehicle"),
                    f"no configured vehicle {body.vehicle!r} (configured: {known})",
                    "not_found",
                )
            ]
        )
    waypoints = service.plans.artifact(record.id, WAYPOINTS) if record.finished else None
    if waypoints is None:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            f"plan {record.id} is {record.status}: it has no mission to upload",
        )
    parts = _part_texts(body, record, service)
    upload_id = uuid.uuid4().hex
    service.uploads.create(upload_id, record.id, vehicle.name)
    try:
        service.operations.submit_upload(upload_id, vehicle, waypoints.decode("utf-8"), parts)
    except VehicleOperationError as exc:  # the upload is stored as failed
        detail = redact_connection(exc.detail, vehicle.url)
        return JSONResponse(
            ErrorMessage(detail=detail).model_dump(),
            exc.status_code,
            headers={"Retry-After": RETRY_AFTER_S},
        )
    return UploadCreated(id=upload_id, status=UploadStatus.QUEUED)


@router.get(
    "/uploads/{upload_id}", response_model=UploadPublic, responses={404: {"model": ErrorMessage}}
)
def get_upload(upload_id: str, service: ServiceDep) -> UploadPublic:
    record = service.uploads.get(upload_id)
    if record is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no upload {upload_id!r}")
    return _public(record, service.vehicles.get(record.vehicle))
