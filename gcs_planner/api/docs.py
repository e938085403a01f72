"""`/docs`: Swagger UI served from the package's own copy (the `swagger-ui-bundle-v2` wheel), so
the page works offline; no CDN is referenced."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

DOCS_PATH = "/docs"
ASSETS_PATH = "/docs/assets"
OAUTH2_REDIRECT_PATH = "/docs/oauth2-redirect"


def swagger_ui_dist() -> Path:
    """The folder of Swagger UI's dist files inside the installed `swagger_ui_bundle` package."""
    vendor = Path(str(resources.files("swagger_ui_bundle") / "vendor"))
    folders = sorted(vendor.glob("swagger-ui-*"))
    if not folders:
        raise RuntimeError(f"no Swagger UI files in {vendor}")
    return folders[-1]


def install_docs(app: FastAPI) -> None:
    """Serve Swagger UI at /docs from local files (create the app with `docs_url=None`)."""
    app.mount(ASSETS_PATH, StaticFiles(directory=swagger_ui_dist()), name="swagger-ui-assets")
    openapi_url = app.openapi_url or "/openapi.json"
    title = f"{app.title} - API"

    @app.get(DOCS_PATH, include_in_schema=False)
    async def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=openapi_url,
            title=title,
            swagger_js_url=f"{ASSETS_PATH}/swagger-ui-bundle.js",
            swagger_css_url=f"{ASSETS_PATH}/swagger-ui.css",
            swagger_favicon_url=f"{ASSETS_PATH}/favicon-32x32.png",
            oauth2_redirect_url=OAUTH2_REDIRECT_PATH,
            swagger_ui_parameters={"validatorUrl": None},
        )

    @app.get(OAUTH2_REDIRECT_PATH, include_in_schema=False)
    async def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()
