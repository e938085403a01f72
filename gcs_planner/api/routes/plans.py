"""Plans: create (checked, then queued for the worker pool), list, read, cancel, and follow over
SSE (events carry ids; a client that reconnects with `Last-Event-ID` gets what it missed)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, status
from fastapi.sse import EventSourceResponse, ServerSentEvent

from gcs_planner.api.deps import PlanDep, ServiceDep, WriteAccess
from gcs_planner.api.models import (
    ErrorMessage,
    PlanCreate,
    PlanCreated,
    PlanEvent,
    PlanPage,
    PlanPublic,
    PlanSummary,
    Progress,
)
from gcs_planner.jobs.events import record_event
from gcs_planner.jobs.status import JobStatus
from gcs_planner.storage.plans import FINAL_STATUSES, PlanRecord

router = APIRouter(prefix="/v1/plans", tags=["plans"])
EVENT_RECHECK_S = 1.0
_NOT_FOUND: dict[int | str, dict[str, object]] = {404: {"model": ErrorMessage}}
_REFUSED: dict[int | str, dict[str, object]] = {
    401: {"model": ErrorMessage},
    413: {"model": ErrorMessage, "description": "the body is over the JSON body limit"},
}


def summary(record: PlanRecord) -> PlanSummary:
    scenario = record.request.get("scenario", {})
    return PlanSummary(
        id=record.id,
        name=str(scenario.get("name", "")) if isinstance(scenario, dict) else "",
        status=record.status,
        created_at=record.created_at,
        updated_at=record.updated_at,
        progress=Progress(
            iteration=record.progress_iteration,
            of=record.progress_of,
            best_cost=record.progress_best_cost,
        ),
        error=record.error,
    )


def public(record: PlanRecord) -> PlanPublic:
    return PlanPublic(
        **summary(record).model_dump(),
        request=record.request,
        report=record.report,
        exports=list(record.artifacts),
    )


@router.post(
    "",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=PlanCreated,
    responses={
        **_REFUSED,
        429: {"model": ErrorMessage, "description": "max_concurrent_jobs plans are active"},
        503: {"model": ErrorMessage, "description": "the scenario checker is busy: retry"},
    },
    dependencies=[WriteAccess],
)
def create_plan(body: PlanCreate, service: ServiceDep) -> PlanCreated:
    """Queue a plan once it passes the checks `gcs-planner plan` makes (422 naming the field)."""
    return PlanCreated(id=service.admit_plan(body), status=JobStatus.QUEUED)


@router.get("", response_model=PlanPage)
def list_plans(
    service: ServiceDep,
    limit: Annotated[int, Query(ge=1, le=100)] = 20,
    offset: Annotated[int, Query(ge=0, le=2**62)] = 0,
) -> PlanPage:
    records, total = service.plans.page(limit, offset)
    return PlanPage(items=[summary(r) for r in records], total=total, limit=limit, offset=offset)


@router.get("/{plan_id}", response_model=PlanPublic, responses=_NOT_FOUND)
def get_plan(record: PlanDep) -> PlanPublic:
    return public(record)


@router.delete(
    "/{plan_id}",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=PlanCreated,
    responses={
        **_NOT_FOUND,
        401: {"model": ErrorMessage},
        409: {"model": ErrorMessage, "description": "the plan has already finished"},
    },
    dependencies=[WriteAccess],
)
def cancel_plan(record: PlanDep, service: ServiceDep) -> PlanCreated:
    """Cancel a queued or running plan; it ends as `cancelled` (a running one within moments)."""
    return PlanCreated(id=record.id, status=service.cancel_plan(record))


def _event(data: dict[str, Any], event_id: str) -> ServerSentEvent:
    event = PlanEvent.model_validate(data)
    name = "done" if event.status in FINAL_STATUSES else "progress"
    return ServerSentEvent(data=event, event=name, id=event_id)


@router.get(
    "/{plan_id}/events",
    response_class=EventSourceResponse,
    responses={
        200: {
            "description": "`progress` events, then one `done` event with the final status; "
            "each has an `id:`"
        },
        404: {
            "description": "no such plan",
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/ErrorMessage"}}
            },
        },
    },
)
async def plan_events(
    record: PlanDep,
    service: ServiceDep,
    last_event_id: Annotated[
        str | None,
        Header(
            alias="Last-Event-ID",
            max_length=64,
            description="the id of the last event received: resume after it",
        ),
    ] = None,
) -> AsyncIterator[ServerSentEvent]:
    """Server-sent events: the current state (or, when resuming, the events missed), each
    progress step, and the final status, which every stream ends with."""
    subscription = service.hub.subscribe(record.id, last_event_id)
    try:
        current = await asyncio.to_thread(service.plans.get, record.id)
        if current is None:
            return
        if not subscription.resumed:
            yield _event(record_event(current), subscription.snapshot_id)
            if current.finished:
                return
        elif current.finished and subscription.queue.empty():  # it saw everything but the end
            yield _event(record_event(current), subscription.snapshot_id)
            return
        while True:
            message = await subscription.next_event(EVENT_RECHECK_S)
            if message is not None:
                event = _event(message, str(message["id"]))
                yield event
                if message["status"] in FINAL_STATUSES:
                    return
                continue
            latest = await asyncio.to_thread(service.plans.get, record.id)
            if latest is None:
                return
            if latest.finished:  # the final event was published before we subscribed
                yield _event(record_event(latest), subscription.snapshot_id)
                return
    finally:
        service.hub.unsubscribe(subscription)
