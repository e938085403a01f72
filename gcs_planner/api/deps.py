"""FastAPI dependencies: the running service, the token check of write endpoints, lookups."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from gcs_planner.api.service import Service
from gcs_planner.api.vehicle_backend import VehicleView
from gcs_planner.storage.plans import PlanRecord

_bearer = HTTPBearer(auto_error=False, description="required on write endpoints when configured")


def get_service(request: Request) -> Service:
    service: Service = request.app.state.service
    return service


ServiceDep = Annotated[Service, Depends(get_service)]


def require_token(
    service: ServiceDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """When tokens are configured, write endpoints need `Authorization: Bearer <token>` of a
    known token (the request gate has already checked its roles)."""
    given = credentials.credentials if credentials is not None else ""
    if service.tokens.principal(given.encode()) is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            "a valid API token is required: Authorization: Bearer <token>",
            headers={"WWW-Authenticate": "Bearer"},
        )


WriteAccess = Depends(require_token)


def existing_plan(plan_id: str, service: ServiceDep) -> PlanRecord:
    record = service.plans.get(plan_id)
    if record is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no plan {plan_id!r}")
    return record


PlanDep = Annotated[PlanRecord, Depends(existing_plan)]


def existing_vehicle(name: str, service: ServiceDep) -> VehicleView:
    """The live link of a configured vehicle, or its mirror in scale-out mode (404 for a name
    that is not configured)."""
    link = service.links.get(name)
    if link is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no configured vehicle {name!r}")
    return link


VehicleDep = Annotated[VehicleView, Depends(existing_vehicle)]
