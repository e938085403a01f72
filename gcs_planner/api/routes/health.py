"""Liveness (`/healthz`) and readiness (`/readyz`: the database answers, the workers are up).

In scale-out mode `workers` means: the broker answers and at least one `gcs-planner worker`'s
heartbeat is alive. Both checks have short timeouts, so /readyz answers 503 while a server is
down (a restarting PostgreSQL, say) and 200 again by itself once it is back."""

from __future__ import annotations

from fastapi import APIRouter, Response, status

from gcs_planner.api.deps import ServiceDep
from gcs_planner.api.models import Health, Readiness

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
async def healthz() -> Health:
    return Health(status="ok")


@router.get(
    "/readyz",
    response_model=Readiness,
    responses={503: {"model": Readiness, "description": "database or workers not ready"}},
)
def readyz(service: ServiceDep, response: Response) -> Readiness:
    database = service.db.ping()
    workers = service.pool.ready
    ready = database and workers
    if not ready:
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
    return Readiness(status="ready" if ready else "not ready", database=database, workers=workers)
