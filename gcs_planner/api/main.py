"""The app factory: `create_app(settings)` builds the app; its lifespan runs the service."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from gcs_planner import __version__
from gcs_planner.api.errors import install_error_handlers
from gcs_planner.api.routes import exports, health, plans, terrains, uploads, vehicles
from gcs_planner.api.service import Service
from gcs_planner.core.config import Settings
from gcs_planner.jobs.plan_job import run_plan_job
from gcs_planner.jobs.worker import JobFn

MULTIPART_OVERHEAD_BYTES = 1 << 20


def create_app(settings: Settings | None = None, job: JobFn = run_plan_job) -> FastAPI:
    """The service app. `job` is the function the workers run for a plan (top level, picklable)."""
    settings = settings if settings is not None else Settings()
    service = Service(settings, job)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        service.start()
        try:
            yield
        finally:
            service.stop()

    app = FastAPI(
        title="gcs-planner",
        version=__version__,
        summary="Plan safe UAV paths with IPSO and upload them as MAVLink missions.",
        lifespan=lifespan,
        max_body_size=settings.max_upload_bytes + MULTIPART_OVERHEAD_BYTES,
    )
    app.state.service = service
    install_error_handlers(app)
    for module in (health, terrains, plans, exports, uploads, vehicles):
        app.include_router(module.router)
    return app
