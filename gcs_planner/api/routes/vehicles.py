"""The vehicles configured on the server (never taken from a request)."""

from __future__ import annotations

from fastapi import APIRouter

from gcs_planner.api.deps import ServiceDep
from gcs_planner.api.models import VehiclePublic

router = APIRouter(prefix="/v1", tags=["vehicles"])


@router.get("/vehicles", response_model=list[VehiclePublic])
async def list_vehicles(service: ServiceDep) -> list[VehiclePublic]:
    return [
        VehiclePublic(
            name=vehicle.name,
            profile=vehicle.profile,
            target_system=vehicle.target_system,
            target_component=vehicle.target_component,
        )
        for vehicle in service.vehicles.values()
    ]
