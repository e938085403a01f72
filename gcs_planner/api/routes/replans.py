"""Re-plans of flying vehicles around pop-up threats (issue 12): `POST /v1/plans/{id}/replans`
re-plans a plan uploaded to a vehicle; `POST /v1/vehicles/{name}/threats` reports threats and
starts a re-plan only when the vehicle's remaining mission enters one. A re-plan is a new plan
record (`GET /v1/plans/{new id}`), run by `gcs_planner.vehicles.replans.ReplanRunner` (in
`gcs-planner vehicles` in scale-out mode, which also reads the vehicle's mission for a threat
report: `service.operations`)."""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from fastapi import APIRouter, HTTPException, status
from fastapi.responses import JSONResponse

from gcs_planner.api.deps import PlanDep, ServiceDep, VehicleDep, WriteAccess
from gcs_planner.api.errors import FieldError, field_error
from gcs_planner.api.models import (
    ErrorMessage,
    PlanCreated,
    ReplanCreate,
    ThreatsAnswer,
    ThreatsReport,
)
from gcs_planner.api.service import RETRY_AFTER_S, Service
from gcs_planner.api.vehicle_backend import (
    FlownMission,
    VehicleOperationError,
    VehicleView,
)
from gcs_planner.jobs.status import JobStatus
from gcs_planner.jobs.uploads import redact_connection
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.scenario import Threat, parse_scenario
from gcs_planner.replan.conflict import Cylinder
from gcs_planner.replan.planning import FAST_BUDGET
from gcs_planner.storage.plans import PlanRecord
from gcs_planner.vehicles.replans import (
    ReplanSpec,
    is_flying,
    load_plan_terrain,
    remaining_conflict,
)
from mission.items import MissionItem

router = APIRouter(prefix="/v1", tags=["replans"])
_REFUSALS: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorMessage},
    404: {"model": ErrorMessage, "description": "no such plan or vehicle"},
    409: {"model": ErrorMessage, "description": "not uploaded to the vehicle, or not flying"},
    429: {"model": ErrorMessage, "description": "max_concurrent_jobs plans are active"},
}


@router.post(
    "/plans/{plan_id}/replans",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=PlanCreated,
    responses=_REFUSALS,
    dependencies=[WriteAccess],
)
def create_replan(body: ReplanCreate, record: PlanDep, service: ServiceDep) -> PlanCreated:
    """Re-plan a plan flown by `vehicle` around `add_threats` (minus `remove_threats`): a new
    plan whose report says `outcome`, `replan_of`, `from_position` and `timeline`."""
    live = service.links.get(body.vehicle)
    if live is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no configured vehicle {body.vehicle!r}")
    if not body.add_threats and not body.remove_threats:
        reason = "give at least one threat to add (or one to remove)"
        raise FieldError([field_error(("body", "add_threats"), reason, "too_short")])
    _check_budget(service, body)
    threats = _changed_threats(service, record, body.add_threats, body.remove_threats)
    if service.uploads.last_verified(live.name, record.id) is None:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            f"plan {record.id} was never uploaded (verified) to vehicle {live.name!r}",
        )
    _require_flying(live)
    budget = {
        "algorithm": body.algorithm or FAST_BUDGET.algorithm,
        "particles": body.particles or FAST_BUDGET.particles,
        "iterations": body.iterations or FAST_BUDGET.iterations,
        "nodes": body.nodes or FAST_BUDGET.nodes,
        "seed": FAST_BUDGET.seed if body.seed is None else body.seed,
    }
    job = _Change(body.add_threats, body.remove_threats, threats, body.upload)
    plan_id = _admit(service, record, live, job, budget)
    return PlanCreated(id=plan_id, status=JobStatus.QUEUED)


@router.post(
    "/vehicles/{name}/threats",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=ThreatsAnswer,
    responses={
        **_REFUSALS,
        200: {"model": ThreatsAnswer, "description": "not_needed: the remaining path is clear"},
        503: {"model": ErrorMessage, "description": "the vehicle's mission cannot be read now"},
        504: {"model": ErrorMessage, "description": "scale-out: `gcs-planner vehicles` is silent"},
    },
    dependencies=[WriteAccess],
)
def report_threats(body: ThreatsReport, live: VehicleDep, service: ServiceDep) -> JSONResponse:
    """Check the vehicle's remaining mission against reported threats: 200 `not_needed` when
    it avoids them, else 202 with the id of the re-plan started (a new plan)."""
    upload = service.uploads.last_verified(live.name)
    record = service.plans.get(upload.plan_id) if upload is not None else None
    if record is None:
        raise HTTPException(
            status.HTTP_409_CONFLICT, f"no plan was uploaded (verified) to vehicle {live.name!r}"
        )
    _require_flying(live)
    added = [_cylinder(threat) for threat in body.threats]
    try:
        scenario = parse_scenario(record.request["scenario"])
        terrain = load_plan_terrain(scenario, service.terrains)
    except (ScenarioError, KeyError, ValueError) as exc:
        raise HTTPException(
            status.HTTP_409_CONFLICT, f"plan {record.id} cannot be checked: {exc}"
        ) from None
    flown = _flown_mission(service, live)
    conflict = remaining_conflict(flown.state, flown.profile, flown.items, scenario, terrain, added)
    if conflict is None:
        answer = ThreatsAnswer(outcome="not_needed", vehicle=live.name, plan_id=record.id)
        return JSONResponse(answer.model_dump(mode="json"), status.HTTP_200_OK)
    budget = {key: record.request[key] for key in ("algorithm", "seed")}
    budget.update(
        particles=FAST_BUDGET.particles, iterations=FAST_BUDGET.iterations, nodes=FAST_BUDGET.nodes
    )
    change = _Change(body.threats, [], _changed_threats(service, record, body.threats, []), True)
    plan_id = _admit(service, record, live, change, budget, flown.items)
    answer = ThreatsAnswer(
        outcome="replanning",
        vehicle=live.name,
        plan_id=record.id,
        id=plan_id,
        status=JobStatus.QUEUED,
        conflict={
            "leg_index": conflict.leg_index,
            "target_seq": conflict.target_seq,
            "threat_index": conflict.threat_index,
            "current_leg": conflict.current_leg,
        },
    )
    return JSONResponse(answer.model_dump(mode="json"), status.HTTP_202_ACCEPTED)


def _require_flying(live: VehicleView) -> None:
    why = is_flying(live.state())
    if why is not None:
        raise HTTPException(status.HTTP_409_CONFLICT, f"vehicle {live.name!r} is not flying: {why}")


def _check_budget(service: Service, body: ReplanCreate) -> None:
    settings = service.settings
    limits = {"particles": settings.max_particles, "iterations": settings.max_iterations,
              "nodes": settings.max_nodes}  # fmt: skip
    errors = [
        field_error(("body", name), f"must be at most {limit} (max_{name})", "less_than_equal")
        for name, limit in limits.items()
        if (getattr(body, name) or 0) > limit
    ]
    if errors:
        raise FieldError(errors)


def _flown_mission(service: Service, live: VehicleView) -> FlownMission:
    """The mission the vehicle holds, its state and its profile (not while a re-plan of it
    runs: 409); 503/409 when unreadable, 504 when the vehicles process does not answer."""
    try:
        return service.operations.download_mission(live.name)
    except VehicleOperationError as exc:
        raise _refused(live, exc) from None


def _refused(live: VehicleView, exc: VehicleOperationError) -> HTTPException:
    detail = redact_connection(exc.detail, live.vehicle.url)
    retry = exc.status_code == status.HTTP_503_SERVICE_UNAVAILABLE
    return HTTPException(
        exc.status_code, detail, headers={"Retry-After": RETRY_AFTER_S} if retry else None
    )


def _cylinder(threat: Threat) -> Cylinder:
    return Cylinder(threat.x_m, threat.y_m, threat.radius_m, threat.top_m)


@dataclass(frozen=True)
class _Change:
    added: Sequence[Threat]
    removed: Sequence[int]
    threats: list[Any]  # the new plan's threats (JSON)
    upload: bool


def _changed_threats(
    service: Service, record: PlanRecord, added: Sequence[Threat], removed: Sequence[int]
) -> list[Any]:
    """The plan's threats (JSON) without those `removed`, plus `added`; 422 for an index the
    plan has not, or for more threats than `max_threats`."""
    threats: list[Any] = list(record.request["scenario"].get("threats", []))
    errors = [
        field_error(("body", "remove_threats", i), f"plan {record.id} has no threat {index}")
        for i, index in enumerate(removed)
        if not 0 <= index < len(threats)
    ]
    kept = [t for i, t in enumerate(threats) if i not in set(removed)]
    new_threats = kept + [threat.model_dump(mode="json") for threat in added]
    limit = service.settings.max_threats
    if len(new_threats) > limit:
        reason = f"the re-plan would have {len(new_threats)} threats, over max_threats={limit}"
        errors.append(field_error(("body", "add_threats"), reason, "too_long"))
    if errors:
        raise FieldError(errors)
    return new_threats


def _admit(
    service: Service,
    record: PlanRecord,
    live: VehicleView,
    change: _Change,
    budget: dict[str, Any],
    old_items: Sequence[MissionItem] | None = None,
) -> str:
    """Store the re-plan as a queued plan and start it; its id. 429 when
    `max_concurrent_jobs` plans are active."""
    scenario: dict[str, Any] = record.request["scenario"]
    added, removed, upload = change.added, change.removed, change.upload
    request = {
        **record.request,
        **budget,
        "scenario": {**scenario, "threats": change.threats},
        "replan": {
            "replan_of": record.id,
            "vehicle": live.name,
            "upload": upload,
            "add_threats": [t.model_dump(mode="json") for t in added],
            "remove_threats": list(removed),
        },
    }
    with service.submit_lock:
        active, limit = service.plans.count_active(), service.settings.max_concurrent_jobs
        if active >= limit:
            raise HTTPException(
                status.HTTP_429_TOO_MANY_REQUESTS,
                f"{limit} plans are queued or running, the limit max_concurrent_jobs={limit}",
                headers={"Retry-After": RETRY_AFTER_S},
            )
        plan_id = uuid.uuid4().hex
        service.plans.create(plan_id, request)
    spec = ReplanSpec(
        plan_id=plan_id,
        replan_of=record.id,
        vehicle=live.name,
        request=request,
        scenario=scenario,
        added=tuple(_cylinder(t) for t in added),
        removed=tuple(removed),
        upload=upload,
        old_items=tuple(old_items) if old_items is not None else None,
    )
    try:
        service.operations.submit_replan(spec)
    except VehicleOperationError as exc:  # the re-plan is stored as failed
        raise _refused(live, exc) from None
    return plan_id
