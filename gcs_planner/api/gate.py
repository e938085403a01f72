"""The request gate: a pure ASGI middleware that answers what it can before any body is read.

In order: a method the path does not have (405, or 204 for `OPTIONS`, each with the path's full
`Allow` list); a write request without the API token (401, from the headers alone); a body over
its route's limit (413 JSON naming the limit, from `Content-Length` or while the body streams in).
JSON bodies are capped at `JSON_BODY_LIMIT_BYTES` (large terrain grids go through
`POST /v1/terrains`), uploads at `max_upload_bytes` plus the multipart framing.
"""

from __future__ import annotations

import secrets
from collections.abc import Iterable

from fastapi import status
from starlette.exceptions import HTTPException
from starlette.responses import JSONResponse, Response
from starlette.routing import BaseRoute, Match
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from gcs_planner.core.config import Settings

JSON_BODY_LIMIT_BYTES = 2 * 1024 * 1024
MULTIPART_OVERHEAD_BYTES = 1 << 20
UPLOAD_ROUTES = frozenset({("POST", "/v1/terrains")})
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
TOKEN_REQUIRED = "a valid API token is required: Authorization: Bearer <token>"


class RequestGate:
    """Wraps the app; `routes` are the app's routes (for the methods each path allows)."""

    def __init__(self, app: ASGIApp, settings: Settings, routes: Iterable[BaseRoute]) -> None:
        self.app = app
        self.settings = settings
        self.routes = routes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        method: str = scope["method"]
        allowed = self._other_methods(scope)
        if allowed is not None:
            headers = {"Allow": ", ".join(allowed)}
            if method == "OPTIONS":
                response: Response = Response(
                    status_code=status.HTTP_204_NO_CONTENT, headers=headers
                )
            else:
                detail = f"{method} is not allowed here; allowed: {headers['Allow']}"
                response = JSONResponse({"detail": detail}, 405, headers=headers)
            await response(scope, receive, send)
            return
        if method not in SAFE_METHODS and not self._authorized(scope):
            await JSONResponse(
                {"detail": TOKEN_REQUIRED}, 401, headers={"WWW-Authenticate": "Bearer"}
            )(scope, receive, send)
            return
        limit, reason = self._body_limit(method, scope["path"])
        declared = _content_length(scope)
        if declared is not None and declared > limit:
            await JSONResponse({"detail": reason}, 413)(scope, receive, send)
            return
        await self.app(scope, _bounded(receive, limit, reason), send)

    def _other_methods(self, scope: Scope) -> list[str] | None:
        """The path's methods when some route has the path but none has this method, else None."""
        methods: set[str] = set()
        for route in self.routes:
            match, _ = route.matches(scope)
            if match == Match.FULL:
                return None
            if match == Match.PARTIAL:
                methods |= set(getattr(route, "methods", None) or ())
        return sorted(methods | {"OPTIONS"}) if methods else None

    def _authorized(self, scope: Scope) -> bool:
        token = self.settings.api_token
        if token is None:
            return True
        given = b""
        for name, value in scope["headers"]:
            if name == b"authorization":
                scheme, _, credentials = value.partition(b" ")
                if scheme.lower() == b"bearer":
                    given = credentials.strip()
        return secrets.compare_digest(given, token.get_secret_value().encode())

    def _body_limit(self, method: str, path: str) -> tuple[int, str]:
        if (method, path.rstrip("/")) in UPLOAD_ROUTES:
            upload = self.settings.max_upload_bytes
            limit = upload + MULTIPART_OVERHEAD_BYTES
            return limit, (
                f"the request body is over the limit max_upload_bytes={upload} "
                f"(plus {MULTIPART_OVERHEAD_BYTES} bytes for the multipart form)"
            )
        return JSON_BODY_LIMIT_BYTES, (
            f"the request body is over the limit of {JSON_BODY_LIMIT_BYTES} bytes for a JSON "
            'request; upload a large terrain grid with POST /v1/terrains and use {"id": ...}'
        )


def _content_length(scope: Scope) -> int | None:
    for name, value in scope["headers"]:
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None


def _bounded(receive: Receive, limit: int, reason: str) -> Receive:
    """`receive` that refuses (413) a streamed body once it grows over `limit` bytes."""
    received = 0

    async def bounded_receive() -> Message:
        nonlocal received
        message = await receive()
        if message["type"] == "http.request":
            received += len(message.get("body", b""))
            if received > limit:
                # FastAPI re-raises an HTTPException met while reading the body; the error
                # handlers turn it into the JSON 413.
                raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE, reason)
        return message

    return bounded_receive
