"""The request gate: a pure ASGI middleware that answers what it can before any body is read.

In order: a method the path does not have (405, or 204 for `OPTIONS`, each with the path's full
`Allow` list); a write request without a valid token (401, from the headers alone) or whose
token's roles may not do it (403, `gcs_planner.api.roles`); a body over its route's limit (413
JSON naming the limit, from `Content-Length` or while the body streams in). Every write that
passes the method check leaves one audit row (`gcs_planner.api.audit`), and every request's
latency goes to the metrics by route template.
JSON bodies are capped at `JSON_BODY_LIMIT_BYTES` (large terrain grids go through
`POST /v1/terrains`), uploads at `max_upload_bytes` plus the multipart framing.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

from fastapi import status
from starlette.exceptions import HTTPException
from starlette.responses import JSONResponse, Response
from starlette.routing import BaseRoute, Match
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from gcs_planner.api.audit import AuditTrail
from gcs_planner.api.metrics import ServiceMetrics
from gcs_planner.api.roles import ANONYMOUS, Principal, Role, TokenBook, write_route
from gcs_planner.core.config import Settings

JSON_BODY_LIMIT_BYTES = 2 * 1024 * 1024
MULTIPART_OVERHEAD_BYTES = 1 << 20
UPLOAD_ROUTES = frozenset({("POST", "/v1/terrains")})
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
TOKEN_REQUIRED = "a valid API token is required: Authorization: Bearer <token>"
AUDIT_PATH = "/v1/audit"
UNMATCHED_ROUTE = "unmatched"


class RequestGate:
    """Wraps the app; `routes` are the app's routes (for the methods each path allows)."""

    def __init__(
        self,
        app: ASGIApp,
        settings: Settings,
        routes: Iterable[BaseRoute],
        tokens: TokenBook | None = None,
        audit: AuditTrail | None = None,
        metrics: ServiceMetrics | None = None,
    ) -> None:
        self.app = app
        self.settings = settings
        self.routes = list(routes)
        self.tokens = tokens if tokens is not None else TokenBook(settings)
        self.audit = audit
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if self.metrics is None:
            await self._gate(scope, receive, send)
            return
        started = time.perf_counter()
        status_code = 500

        async def timed_send(message: Message) -> None:
            nonlocal status_code
            if message["type"] == "http.response.start":
                status_code = int(message["status"])
            await send(message)

        try:
            await self._gate(scope, receive, timed_send)
        finally:
            route = self._route_template(scope)
            seconds = time.perf_counter() - started
            self.metrics.observe_request(scope["method"], route, status_code, seconds)

    async def _gate(self, scope: Scope, receive: Receive, send: Send) -> None:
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
        principal = self.tokens.principal(_bearer_token(scope))
        if method in SAFE_METHODS:
            refusal = self._read_refusal(scope["path"], principal)
            if refusal is not None:
                await refusal(scope, receive, send)
                return
            await self.app(scope, receive, send)
            return
        action, role, vehicle = write_route(method, scope["path"])
        write = self.audit.write(scope, principal, action, role, vehicle) if self.audit else None
        if write is not None:
            send = write.watch(send)
            receive = write.sniff(receive)
        try:
            await self._write(scope, receive, send, principal, role)
        finally:
            if write is not None:
                await write.record()

    async def _write(
        self, scope: Scope, receive: Receive, send: Send, who: Principal | None, role: Role
    ) -> None:
        if who is None:
            await _unauthorized()(scope, receive, send)
            return
        if not who.may(role):
            await _forbidden(who, role)(scope, receive, send)
            return
        limit, reason = self._body_limit(scope["method"], scope["path"])
        declared = _content_length(scope)
        if declared is not None and declared > limit:
            await JSONResponse({"detail": reason}, 413)(scope, receive, send)
            return
        await self.app(scope, _bounded(receive, limit, reason), send)

    def _read_refusal(self, path: str, who: Principal | None) -> Response | None:
        """401 / 403 for a read this principal may not do; None when it may."""
        audit_read = path.rstrip("/") == AUDIT_PATH
        token_read = self.tokens.reads_need_token and path.startswith("/v1/")
        if who is None and (audit_read or token_read):
            return _unauthorized()
        if who is not None and audit_read and not who.may(Role.OPERATOR):
            return _forbidden(who, Role.OPERATOR)
        return None

    def _route_template(self, scope: Scope) -> str:
        for route in self.routes:
            match, _ = route.matches(scope)
            if match == Match.FULL:
                return str(getattr(route, "path", UNMATCHED_ROUTE))
        return UNMATCHED_ROUTE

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


def _bearer_token(scope: Scope) -> bytes | None:
    for name, value in scope["headers"]:
        if name == b"authorization":
            scheme, _, credentials = value.partition(b" ")
            if scheme.lower() == b"bearer":
                return bytes(credentials).strip()
    return None


def _unauthorized() -> Response:
    return JSONResponse({"detail": TOKEN_REQUIRED}, 401, headers={"WWW-Authenticate": "Bearer"})


def _forbidden(who: Principal, role: Role) -> Response:
    name = who.name if who.name != ANONYMOUS else "this request"
    detail = f"token {name!r} may not do this: it needs the role {role.value!r}"
    return JSONResponse({"detail": detail}, 403)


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
