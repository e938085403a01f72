"""Error responses: 422 with field paths and reasons, JSON for every HTTP error, no tracebacks.

Every 422 has FastAPI's shape, `{"detail": [{"loc", "msg", "type", "field"}]}`, where `field` is
the dotted path into the body ("scenario.start.agl_m", "particles").
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from typing import Any

from fastapi import FastAPI, Request, status
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from gcs_planner.planning.scenario import FINITE_NUMBER

LOG = logging.getLogger(__name__)
_SOURCES = {"body", "query", "path", "header", "cookie"}


class FieldError(Exception):
    """Bad input found by a route (a limit, an unknown id in the body): one or more field errors."""

    def __init__(self, errors: Sequence[dict[str, Any]]) -> None:
        super().__init__("; ".join(f"{e['field']}: {e['msg']}" for e in errors))
        self.errors = list(errors)


def field_error(loc: Sequence[str | int], msg: str, kind: str = "value_error") -> dict[str, Any]:
    return {"loc": list(loc), "msg": msg, "type": kind, "field": field_path(loc)}


def field_path(loc: Iterable[str | int]) -> str:
    """(body, scenario, terrain, GridTerrain, grid_m, 0) -> "scenario.terrain.grid_m[0]"."""
    path = ""
    for index, part in enumerate(loc):
        if isinstance(part, int):
            path += f"[{part}]"
        elif index == 0 and part in _SOURCES:
            continue
        elif _is_tag(part):
            continue  # a union member's tag or a validator's name, not a field
        else:
            path += f".{part}" if path else part
    return path or "body"


def _is_tag(part: str | int) -> bool:
    return isinstance(part, str) and ("[" in part or (part[:1].isupper() and part.isidentifier()))


def _validation_errors(exc: RequestValidationError) -> list[dict[str, Any]]:
    """Pydantic's errors as field errors; a union that no member matched is reported once."""
    errors: list[dict[str, Any]] = []
    unions: dict[tuple[str | int, ...], list[dict[str, Any]]] = {}
    for error in exc.errors():
        loc = tuple(part if isinstance(part, int) else str(part) for part in error.get("loc", ()))
        message = str(error.get("msg", "invalid value")).removeprefix("Value error, ")
        if error.get("type") == "finite_number":  # JSON's NaN and Infinity extensions
            message = FINITE_NUMBER
        item = field_error(loc, message, str(error.get("type", "value_error")))
        tag = next((i for i, part in enumerate(loc) if _is_tag(part)), None)
        if tag is None:
            errors.append(item)
        else:
            unions.setdefault(loc[:tag], []).append(item | {"tag": loc[tag]})
    for prefix, members in unions.items():
        meant = [e for e in members if e["type"] not in {"missing", "extra_forbidden"}]
        if meant:  # a member failed on a value, not on its keys: that member was meant
            errors.extend({k: v for k, v in e.items() if k != "tag"} for e in meant)
            continue
        forms = ", ".join(dict.fromkeys(str(e["tag"]) for e in members))
        errors.append(field_error(prefix, f"matches none of the accepted forms: {forms}"))
    seen: set[tuple[str, str]] = set()
    unique = []
    for error in errors:
        key = (error["field"], error["msg"])
        if key not in seen:
            seen.add(key)
            unique.append(error)
    return unique


async def _on_validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return JSONResponse({"detail": _validation_errors(exc)}, status.HTTP_422_UNPROCESSABLE_CONTENT)


async def _on_field_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, FieldError)
    return JSONResponse({"detail": exc.errors}, status.HTTP_422_UNPROCESSABLE_CONTENT)


async def _on_http_error(request: Request, exc: Exception) -> Response:
    """FastAPI answers a body it cannot decode with 400; bad input is a 422 here."""
    assert isinstance(exc, StarletteHTTPException)
    if exc.status_code == status.HTTP_400_BAD_REQUEST:
        detail = [field_error(("body",), f"cannot be decoded: {exc.detail}", "body_decode")]
        return JSONResponse({"detail": detail}, status.HTTP_422_UNPROCESSABLE_CONTENT)
    return await http_exception_handler(request, exc)


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    LOG.error("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return JSONResponse(
        {"detail": "internal error: the request could not be completed"},
        status.HTTP_500_INTERNAL_SERVER_ERROR,
    )


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _on_validation_error)
    app.add_exception_handler(FieldError, _on_field_error)
    app.add_exception_handler(StarletteHTTPException, _on_http_error)
    app.add_exception_handler(Exception, _on_unexpected)
