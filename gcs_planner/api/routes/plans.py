"""Plans: create (queued for the worker pool), list, read, cancel, and follow over SSE."""

from __future__ import annotations

import asyncio
import uuid
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, status
from fastapi.sse import EventSourceResponse, ServerSentEvent

from gcs_planner.api.deps import PlanDep, ServiceDep, WriteAccess
from gcs_planner.api.errors import FieldError
from gcs_planner.api.limits import plan_request_errors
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
from gcs_planner.storage.plans import FINAL_STATUSES, PlanRecord

router = APIRouter(prefix="/v1/plans", tags=["plans"])
EVENT_RECHECK_S = 1.0
_NOT_FOUND: dict[int | str, dict[str, object]] = {404: {"model": ErrorMessage}}


def summary(record: PlanRecord) -> PlanSummary:
    scenario = record.request.get("scenario", {})
    return PlanSummary(
        id=record.id,
        name=str(scenario.get("name", "")) if isinstance(scenario, dict) else "",
        status=record.status,  # type: ignore[arg-type]  # the DB holds only PlanStatus values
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
        401: {"model": ErrorMessage},
        429: {"model": ErrorMessage, "description": "max_concurrent_jobs plans are active"},
    },
    dependencies=[WriteAccess],
)
def create_plan(body: PlanCreate, service: ServiceDep) -> PlanCreated:
    errors = plan_request_errors(body, service.settings, service.terrains)
    if errors:
        raise FieldError(errors)
    limit = service.settings.max_concurrent_jobs
    with service.submit_lock:
        if service.plans.count_active() >= limit:
            raise HTTPException(
                status.HTTP_429_TOO_MANY_REQUESTS,
                f"{limit} plans are queued or running, the limit max_concurrent_jobs={limit}",
            )
        plan_id = uuid.uuid4().hex
        request = body.model_dump(mode="json")
        service.plans.create(plan_id, request)
        service.submit(plan_id, request)
    return PlanCreated(id=plan_id, status="queued")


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
    if record.finished:
        message = f"plan {record.id} is already {record.status}"
        raise HTTPException(status.HTTP_409_CONFLICT, message)
    if not service.pool.cancel(record.id):
        service.plans.request_cancel(record.id)
        service.plans.finish(record.id, "cancelled", error="cancelled by request")
    current = service.plans.get(record.id)
    state = current.status if current is not None else record.status
    return PlanCreated(id=record.id, status=state)  # type: ignore[arg-type]


def _event(data: PlanEvent) -> ServerSentEvent:
    return ServerSentEvent(data=data, event="done" if data.status in FINAL_STATUSES else "progress")


def _record_event(record: PlanRecord) -> PlanEvent:
    return PlanEvent(
        status=record.status,  # type: ignore[arg-type]
        iteration=record.progress_iteration,
        of=record.progress_of,
        best_cost=record.progress_best_cost,
        error=record.error,
    )


@router.get(
    "/{plan_id}/events",
    response_class=EventSourceResponse,
    responses={
        200: {"description": "`progress` events, then one `done` event with the final status"},
        404: {
            "description": "no such plan",
            "content": {
                "application/json": {"schema": {"$ref": "#/components/schemas/ErrorMessage"}}
            },
        },
    },
)
async def plan_events(record: PlanDep, service: ServiceDep) -> AsyncIterator[ServerSentEvent]:
    """Server-sent events: the current state, each progress step, and the final status."""
    subscription = service.hub.subscribe(record.id)
    try:
        current = await asyncio.to_thread(service.plans.get, record.id)
        if current is None:
            return
        yield _event(_record_event(current))
        while not current.finished:
            message = await subscription.next_event(EVENT_RECHECK_S)
            if message is not None:
                event = PlanEvent.model_validate(message)
                yield _event(event)
                if event.status in FINAL_STATUSES:
                    return
                continue
            latest = await asyncio.to_thread(service.plans.get, record.id)
            if latest is None:
                return
            if latest.finished:  # the final event was published before we subscribed
                yield _event(_record_event(latest))
                return
            current = latest
    finally:
        service.hub.unsubscribe(subscription)
