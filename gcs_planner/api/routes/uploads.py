"""Uploads of a plan's mission to a configured vehicle, and their outcome."""

from __future__ import annotations

import uuid

from fastapi import APIRouter, HTTPException, status

from gcs_planner.api.deps import PlanDep, ServiceDep, WriteAccess
from gcs_planner.api.errors import FieldError, field_error
from gcs_planner.api.models import (
    ErrorMessage,
    Readback,
    UploadCreate,
    UploadCreated,
    UploadPublic,
)
from gcs_planner.storage.uploads import UploadRecord

router = APIRouter(prefix="/v1", tags=["uploads"])
WAYPOINTS = "mission.waypoints"


def _public(record: UploadRecord) -> UploadPublic:
    return UploadPublic(
        id=record.id,
        plan_id=record.plan_id,
        vehicle=record.vehicle,
        status=record.status,  # type: ignore[arg-type]  # the DB holds only UploadStatus values
        created_at=record.created_at,
        updated_at=record.updated_at,
        ack_code=record.ack_code,
        ack_name=record.ack_name,
        timed_out=record.timed_out,
        error=record.error,
        readback=Readback.model_validate(record.readback) if record.readback else None,
    )


@router.post(
    "/plans/{plan_id}/uploads",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=UploadCreated,
    responses={
        401: {"model": ErrorMessage},
        404: {"model": ErrorMessage},
        409: {"model": ErrorMessage, "description": "the plan has no mission to upload"},
    },
    dependencies=[WriteAccess],
)
def create_upload(body: UploadCreate, record: PlanDep, service: ServiceDep) -> UploadCreated:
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
    upload_id = uuid.uuid4().hex
    service.uploads.create(upload_id, record.id, vehicle.name)
    service.uploader.submit(upload_id, vehicle, waypoints.decode("utf-8"))
    return UploadCreated(id=upload_id, status="queued")


@router.get(
    "/uploads/{upload_id}", response_model=UploadPublic, responses={404: {"model": ErrorMessage}}
)
def get_upload(upload_id: str, service: ServiceDep) -> UploadPublic:
    record = service.uploads.get(upload_id)
    if record is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no upload {upload_id!r}")
    return _public(record)
