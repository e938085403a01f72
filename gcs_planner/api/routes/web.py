"""The operator's web page: `GET /` and its static files (`/web/...`, package data of
`gcs_planner.web`), Leaflet from the `xstatic-leaflet` package (`/web/vendor/leaflet/...`), and
`/web/config.json` (whether writes need a token). Everything is local: the page works offline.
"""

from __future__ import annotations

import mimetypes
from importlib import resources
from pathlib import Path

from fastapi import APIRouter, HTTPException, Response, status
from fastapi.responses import HTMLResponse

from gcs_planner import __version__
from gcs_planner.api.deps import ServiceDep

router = APIRouter(tags=["web"], include_in_schema=False)
WEB_PACKAGE = "gcs_planner.web"
LEAFLET_PACKAGE = "xstatic.pkg.leaflet"  # its files are in the package's data/ folder
LEAFLET_FILES = frozenset({"leaflet.js", "leaflet.css"})
MEDIA_TYPES = {
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".html": "text/html; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
}
NO_CACHE = {"Cache-Control": "no-cache"}


def _media_type(name: str) -> str:
    suffix = Path(name).suffix
    return MEDIA_TYPES.get(suffix) or mimetypes.guess_type(name)[0] or "application/octet-stream"


def _package_file(name: str) -> bytes:
    """A file of the web package by its plain name (no folders, no dot files)."""
    if "/" in name or "\\" in name or name.startswith(".") or name.endswith(".py"):
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no page file {name!r}")
    resource = resources.files(WEB_PACKAGE).joinpath(name)
    if not resource.is_file():
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no page file {name!r}")
    return resource.read_bytes()


@router.get("/", response_class=HTMLResponse)
def index() -> Response:
    return Response(_package_file("index.html"), media_type=MEDIA_TYPES[".html"], headers=NO_CACHE)


@router.get("/web/config.json")
def page_config(service: ServiceDep) -> dict[str, object]:
    return {"token_required": service.settings.api_token is not None, "version": __version__}


@router.get("/web/vendor/leaflet/{path:path}")
def leaflet_file(path: str) -> Response:
    """Leaflet's script, stylesheet and marker images."""
    parts = path.split("/")
    allowed = path in LEAFLET_FILES or (
        len(parts) == 2 and parts[0] == "images" and parts[1].endswith(".png")
    )
    file = resources.files(LEAFLET_PACKAGE).joinpath("data", *parts)
    if not allowed or ".." in parts or not file.is_file():
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"no map library file {path!r}")
    return Response(file.read_bytes(), media_type=_media_type(path), headers=NO_CACHE)


@router.get("/web/{name}")
def page_file(name: str) -> Response:
    return Response(_package_file(name), media_type=_media_type(name), headers=NO_CACHE)
