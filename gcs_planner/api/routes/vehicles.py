"""The vehicles configured on the server (never taken from a request): their configuration, the
state the service follows over each vehicle's live link (also as server-sent events), the
recent track, and the operator's commands. No answer shows a vehicle's connection string.

In scale-out mode the state and track are those `gcs-planner vehicles` publishes, and a command
runs there (`service.operations`); the answers are the same."""

from __future__ import annotations

import time
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Query, status
from fastapi.responses import JSONResponse
from fastapi.sse import EventSourceResponse, ServerSentEvent

from gcs_planner.api.deps import ServiceDep, VehicleDep, WriteAccess
from gcs_planner.api.errors import FieldError, field_error
from gcs_planner.api.models import (
    CommandCreate,
    CommandRefusal,
    CommandResult,
    ErrorMessage,
    TrackPointPublic,
    VehicleDetail,
    VehicleEvent,
    VehicleLinkPublic,
    VehiclePublic,
    VehicleStatePublic,
    VehicleTrack,
)
from gcs_planner.api.vehicle_backend import VehicleOperationError, VehicleView
from gcs_planner.core.config import VehicleConfig
from gcs_planner.jobs.uploads import redact_connection
from gcs_planner.vehicles.feed import follow
from mission.link.telemetry import VehicleState

router = APIRouter(prefix="/v1", tags=["vehicles"])
EVENT_PERIOD_S = 0.4  # a state event at least this often: >= 2 Hz
RETRY_AFTER_S = "5"
_NOT_FOUND: dict[int | str, dict[str, Any]] = {404: {"model": ErrorMessage}}


def _public(vehicle: VehicleConfig) -> VehiclePublic:
    return VehiclePublic(
        name=vehicle.name,
        profile=vehicle.profile,
        target_system=vehicle.target_system,
        target_component=vehicle.target_component,
    )


def _state(state: VehicleState) -> VehicleStatePublic:
    return VehicleStatePublic.model_validate(state.to_dict())


@router.get("/vehicles", response_model=list[VehiclePublic])
async def list_vehicles(service: ServiceDep) -> list[VehiclePublic]:
    return [_public(vehicle) for vehicle in service.vehicles.values()]


@router.get("/vehicles/{name}", response_model=VehicleDetail, responses=_NOT_FOUND)
def get_vehicle(live: VehicleDep) -> VehicleDetail:
    """The vehicle's configuration (without its connection), its link and its state."""
    link = live.status()
    error = redact_connection(link.error, live.vehicle.url) if link.error is not None else None
    return VehicleDetail(
        **_public(live.vehicle).model_dump(),
        link=VehicleLinkPublic(open=link.open, opens=link.opens, error=error),
        state=_state(live.state()),
    )


@router.get(
    "/vehicles/{name}/track",
    response_model=VehicleTrack,
    responses={**_NOT_FOUND, 503: {"model": ErrorMessage, "description": "track unreadable"}},
)
def vehicle_track(
    live: VehicleDep,
    since_s: Annotated[
        float | None,
        Query(
            ge=0,
            allow_inf_nan=False,
            description="UNIX time, seconds: only positions received after it "
            "(e.g. the `now_s` of the previous answer)",
        ),
    ] = None,
) -> VehicleTrack | JSONResponse:
    """The vehicle's recent positions, oldest first, from a ring buffer of `capacity`."""
    now_s = time.time()
    try:
        track = live.track.since(since_s)
    except VehicleOperationError as exc:  # scale-out: Redis holds the track
        return _failure(live, exc.status_code, exc.detail)
    points = [
        TrackPointPublic(
            t_s=point.t_s,
            lat_deg=point.lat_deg,
            lon_deg=point.lon_deg,
            alt_amsl_m=point.alt_amsl_m,
            alt_rel_m=point.alt_rel_m,
        )
        for point in track
    ]
    return VehicleTrack(vehicle=live.name, now_s=now_s, capacity=live.track.capacity, points=points)


@router.get(
    "/vehicles/{name}/events",
    response_class=EventSourceResponse,
    responses={
        200: {
            "description": "`state` events at least twice a second, and a `change` event on "
            "every change of connected, armed, mode, mission seq and state, reached seq or fence"
        },
        404: {
            "description": "no such vehicle",
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/ErrorMessage"}}
            },
        },
    },
)
async def vehicle_events(live: VehicleDep) -> AsyncIterator[ServerSentEvent]:
    """Server-sent events of the vehicle's state (`VehicleEvent`), until the client leaves."""
    async for event in follow(live.feed, live.state, EVENT_PERIOD_S):
        data = VehicleEvent(**_state(event.state).model_dump(), changed=list(event.changed))
        yield ServerSentEvent(data=data, event=event.name)


@router.post(
    "/vehicles/{name}/commands",
    response_model=CommandResult,
    responses={
        401: {"model": ErrorMessage},
        404: {"model": ErrorMessage},
        409: {"model": CommandRefusal, "description": "the vehicle refused (COMMAND_ACK)"},
        503: {"model": ErrorMessage, "description": "the service has no open link to it"},
        504: {"model": ErrorMessage, "description": "the vehicle is silent or did not answer"},
    },
    dependencies=[WriteAccess],
)
def vehicle_command(
    body: CommandCreate, live: VehicleDep, service: ServiceDep
) -> CommandResult | JSONResponse:
    """Run a command on the vehicle over its live link; 200 once it answers ACCEPTED."""
    _check_seq(body)
    try:
        reply = service.operations.command(live.name, body.command, body.seq)
    except VehicleOperationError as exc:
        return _failure(live, exc.status_code, exc.detail, exc.result)
    return CommandResult(
        vehicle=live.name,
        command=body.command,
        mav_command=reply.mav_command,
        result=reply.result,
        attempts=reply.attempts,
        via=reply.via,
    )


def _check_seq(body: CommandCreate) -> None:
    if body.command == "set_current" and body.seq is None:
        reason = "set_current needs seq, the mission item to fly next"
        raise FieldError([field_error(("body", "seq"), reason, "missing")])
    if body.command != "set_current" and body.seq is not None:
        reason = f"seq is only taken by set_current, not by {body.command}"
        raise FieldError([field_error(("body", "seq"), reason, "extra_forbidden")])


def _failure(live: VehicleView, code: int, detail: str, result: str | None = None) -> JSONResponse:
    detail = redact_connection(detail, live.vehicle.url)
    if code == status.HTTP_409_CONFLICT:
        return JSONResponse(CommandRefusal(detail=detail, result=result).model_dump(), code)
    headers = (
        {"Retry-After": RETRY_AFTER_S} if code == status.HTTP_503_SERVICE_UNAVAILABLE else None
    )
    return JSONResponse(ErrorMessage(detail=detail).model_dump(), code, headers=headers)
