"""The audit trail of writes: what the request gate records, and `GET /v1/audit` (operators).

One row per write request that reaches the gate's token check, refused or not: who (the token's
name), the action and role it needs, the vehicle (from the path, or the upload's JSON body), the
HTTP status and its outcome (`ok`, `refused` for 401/403, `invalid` for other 4xx, `error`).
"""

from __future__ import annotations

import json
import logging
from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request
from pydantic import BaseModel
from sqlalchemy.exc import SQLAlchemyError
from starlette.concurrency import run_in_threadpool
from starlette.types import Message, Receive, Scope, Send

from gcs_planner.api.roles import ANONYMOUS, Principal, Role
from gcs_planner.storage.audit import AuditEntry, AuditRepository

LOG = logging.getLogger(__name__)
BODY_SNIFF_BYTES = 64 * 1024  # enough for an upload request's JSON; larger bodies are not parsed
VEHICLE_IN_BODY = frozenset({"upload.create"})


def outcome_of(status_code: int) -> str:
    if status_code < 400:
        return "ok"
    if status_code in (401, 403):
        return "refused"
    return "invalid" if status_code < 500 else "error"


class PendingWrite:
    """One write in flight: watches its response status (and body, for the vehicle)."""

    def __init__(self, repository: AuditRepository, entry: AuditEntry) -> None:
        self.repository = repository
        self.entry = entry
        self.status_code = 500  # a request that ends without a response was an error
        self._body = bytearray()
        self._sniff = entry.action in VEHICLE_IN_BODY and entry.vehicle is None

    def watch(self, send: Send) -> Send:
        async def watched(message: Message) -> None:
            if message["type"] == "http.response.start":
                self.status_code = int(message["status"])
            await send(message)

        return watched

    def sniff(self, receive: Receive) -> Receive:
        async def sniffed() -> Message:
            message = await receive()
            if self._sniff and message["type"] == "http.request":
                self._body += message.get("body", b"")[: BODY_SNIFF_BYTES - len(self._body)]
            return message

        return sniffed

    def _vehicle(self) -> str | None:
        if self.entry.vehicle is not None or not self._body:
            return self.entry.vehicle
        try:
            body = json.loads(bytes(self._body))
        except (ValueError, UnicodeDecodeError):
            return None
        vehicle = body.get("vehicle") if isinstance(body, dict) else None
        return vehicle[:64] if isinstance(vehicle, str) else None

    async def record(self) -> None:
        entry = AuditEntry(
            actor=self.entry.actor,
            role=self.entry.role,
            method=self.entry.method,
            path=self.entry.path,
            action=self.entry.action,
            vehicle=self._vehicle(),
            status_code=self.status_code,
            outcome=outcome_of(self.status_code),
        )
        try:
            await run_in_threadpool(self.repository.record, entry)
        except SQLAlchemyError:
            LOG.exception("could not record the audit row of %s %s", entry.method, entry.path)


class AuditTrail:
    def __init__(self, repository: AuditRepository) -> None:
        self.repository = repository

    def write(
        self, scope: Scope, who: Principal | None, action: str, role: Role, vehicle: str | None
    ) -> PendingWrite:
        entry = AuditEntry(
            actor=who.name if who is not None else ANONYMOUS,
            role=role.value,
            method=scope["method"],
            path=scope["path"][:512],
            action=action,
            vehicle=vehicle,
            status_code=0,
            outcome="",
        )
        return PendingWrite(self.repository, entry)


class AuditRow(BaseModel):
    at: str
    actor: str
    role: str
    method: str
    path: str
    action: str
    vehicle: str | None
    status_code: int
    outcome: str


class AuditPage(BaseModel):
    items: list[AuditRow]
    total: int
    limit: int
    offset: int


router = APIRouter(prefix="/v1/audit", tags=["audit"])


def _repository(request: Request) -> AuditRepository:
    repository: AuditRepository = request.app.state.service.audit
    return repository


@router.get("", response_model=AuditPage)
def list_audit(
    repository: Annotated[AuditRepository, Depends(_repository)],
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=2**62)] = 0,
    vehicle: Annotated[str | None, Query(max_length=64)] = None,
) -> AuditPage:
    """The audit trail, newest first (operators only: the request gate checks the role)."""
    entries, total = repository.page(limit, offset, vehicle)
    items = [AuditRow(**entry.__dict__) for entry in entries]
    return AuditPage(items=items, total=total, limit=limit, offset=offset)
