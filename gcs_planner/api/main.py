"""The app factory: `create_app(settings)` builds the app; its lifespan runs the service.

Every request passes the `RequestGate` first (methods, token and body size, before any body is
read); `/docs` is Swagger UI from local files."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from starlette.routing import Mount, Route

from gcs_planner import __version__
from gcs_planner.api import audit, metrics
from gcs_planner.api.audit import AuditTrail
from gcs_planner.api.docs import install_docs
from gcs_planner.api.errors import install_error_handlers
from gcs_planner.api.gate import RequestGate
from gcs_planner.api.routes import (
    exports,
    health,
    hillshade,
    plans,
    replans,
    terrains,
    uploads,
    vehicles,
    web,
)
from gcs_planner.api.service import Service
from gcs_planner.core.config import Settings
from gcs_planner.jobs.plan_job import run_plan_job
from gcs_planner.jobs.worker import JobFn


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
        docs_url=None,
        redoc_url=None,
    )
    app.state.service = service
    install_error_handlers(app)
    routers = [module.router for module in (health, terrains, plans, exports, uploads, vehicles)]
    routers.append(replans.router)
    routers += [hillshade.router, web.router]  # the operator's page and its map layer
    routers += [audit.router, metrics.router]
    for router in routers:
        app.include_router(router)
    install_docs(app)
    # The app's own routes and each router's (included routers are not flattened in app.routes).
    routes = [route for route in app.router.routes if isinstance(route, Route | Mount)]
    routes += [route for router in routers for route in router.routes]
    app.add_middleware(
        RequestGate,
        settings=settings,
        routes=routes,
        tokens=service.tokens,
        audit=AuditTrail(service.audit),
        metrics=service.metrics,
    )
    return app
