"""The web map's base layer: a terrain's hillshade PNG (with contours) and its geometry as JSON.

Stored terrains are decoded and drawn in the service's isolated helper, like every uploaded
DEM; the built-in terrain is drawn once per app run and kept on the app's state. A terrain never
changes under its id, so the answers may be cached by the browser.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from typing import Any, TypeVar

from fastapi import APIRouter, HTTPException, Request, Response, status
from fastapi.responses import JSONResponse

from gcs_planner.api.deps import ServiceDep
from gcs_planner.api.isolation import IsolationBusyError, IsolationError
from gcs_planner.api.models import ErrorMessage
from gcs_planner.terrain_io import jacksboro_terrain
from gcs_planner.terrain_render import (
    hillshade_png,
    stored_hillshade_png,
    stored_terrain_meta,
    terrain_meta,
)

router = APIRouter(prefix="/v1/terrains", tags=["terrains"])
BUILTIN_TERRAINS = ("jacksboro",)
CACHE_HEADERS = {"Cache-Control": "public, max-age=86400, immutable"}
RETRY_AFTER_S = "5"
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorMessage},
    503: {"model": ErrorMessage, "description": "the terrain decoder is busy: retry"},
}
_PNG: dict[int | str, dict[str, Any]] = {200: {"content": {"image/png": {}}}, **_ERRORS}
T = TypeVar("T")


class BuiltinRenders:
    """The built-in terrains' PNG and geometry, drawn on first use (one per app)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._png: dict[str, bytes] = {}
        self._meta: dict[str, dict[str, Any]] = {}

    def png(self, name: str) -> bytes:
        with self._lock:
            if name not in self._png:
                self._png[name] = hillshade_png(jacksboro_terrain())
            return self._png[name]

    def meta(self, name: str) -> dict[str, Any]:
        with self._lock:
            if name not in self._meta:
                self._meta[name] = terrain_meta(jacksboro_terrain())
            return self._meta[name]


def _renders(request: Request) -> BuiltinRenders:
    renders: BuiltinRenders | None = getattr(request.app.state, "builtin_renders", None)
    if renders is None:
        renders = request.app.state.builtin_renders = BuiltinRenders()
    return renders


def _builtin(name: str) -> str:
    if name not in BUILTIN_TERRAINS:
        raise HTTPException(
            status.HTTP_404_NOT_FOUND,
            f"no built-in terrain {name!r}; there is {', '.join(BUILTIN_TERRAINS)}",
        )
    return name


def _in_helper(service: ServiceDep, function: Callable[..., T | None], terrain_id: str) -> T:
    settings = service.settings
    try:
        result = service.checker.call(
            function, settings.database, terrain_id, settings.max_grid_cells
        )
    except IsolationBusyError as exc:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            f"the terrain decoder is busy, retry: {exc.reason}",
            headers={"Retry-After": RETRY_AFTER_S},
        ) from None
    except IsolationError as exc:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE, f"the terrain cannot be drawn: it {exc.reason}"
        ) from None
    if result is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no terrain {terrain_id!r}")
    return result


@router.get("/builtin/{name}/hillshade.png", response_class=Response, responses=_PNG)
async def builtin_hillshade(name: str, request: Request) -> Response:
    """The built-in terrain shaded, with contour lines (covers the cells' outer edges)."""
    png = await asyncio.to_thread(_renders(request).png, _builtin(name))
    return Response(png, media_type="image/png", headers=CACHE_HEADERS)


@router.get("/builtin/{name}/hillshade.json", responses=_ERRORS)
async def builtin_geometry(name: str, request: Request) -> JSONResponse:
    """The built-in terrain's size, image bounds in local metres, heights and a coarse grid."""
    meta = await asyncio.to_thread(_renders(request).meta, _builtin(name))
    return JSONResponse(meta, headers=CACHE_HEADERS)


@router.get("/{terrain_id}/hillshade.png", response_class=Response, responses=_PNG)
def stored_hillshade(terrain_id: str, service: ServiceDep) -> Response:
    """A stored terrain shaded, with contour lines (covers the cells' outer edges)."""
    png: bytes = _in_helper(service, stored_hillshade_png, terrain_id)
    return Response(png, media_type="image/png", headers=CACHE_HEADERS)


@router.get("/{terrain_id}/hillshade.json", responses=_ERRORS)
def stored_geometry(terrain_id: str, service: ServiceDep) -> JSONResponse:
    """A stored terrain's size, image bounds in local metres, heights and a coarse grid."""
    meta: dict[str, Any] = _in_helper(service, stored_terrain_meta, terrain_id)
    return JSONResponse(meta, headers=CACHE_HEADERS)
