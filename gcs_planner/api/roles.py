"""Named API tokens with roles, and what each write route needs.

`GCS_PLANNER_TOKENS_FILE` (TOML `[[tokens]]` tables, or JSON `{"tokens": [...]}`) lists tokens by
name with the SHA-256 of the token, never the token itself:

    [[tokens]]
    name = "alice"
    sha256 = "<hex SHA-256 of the token>"  # printf %s TOKEN | sha256sum
    roles = ["planner"]

Roles: `viewer` reads; `planner` creates terrains and plans and cancels plans; `operator` uploads
missions, commands vehicles, re-plans and reads the audit trail. Every role reads. The single
`GCS_PLANNER_API_TOKEN` holds every role. With a tokens file, reads under `/v1/` need a token too.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import re
import tomllib
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from pydantic import BaseModel, Field, ValidationError

from gcs_planner.core.config import Settings


class Role(StrEnum):
    VIEWER = "viewer"
    PLANNER = "planner"
    OPERATOR = "operator"


ALL_ROLES = frozenset(Role)
API_TOKEN_NAME = "api-token"
ANONYMOUS = "anonymous"


@dataclass(frozen=True)
class Principal:
    """Who a request is: a token's name and its roles (`ANONYMOUS` with every role when the
    service has no token configured at all)."""

    name: str
    roles: frozenset[Role]

    def may(self, role: Role) -> bool:
        """Every role includes the viewer's reads."""
        return role in self.roles or (role is Role.VIEWER and bool(self.roles))


@dataclass(frozen=True)
class WriteRoute:
    method: str
    pattern: re.Pattern[str]
    action: str
    role: Role
    vehicle_group: str | None = None  # the path group naming the vehicle, if any


def _route(method: str, path: str, action: str, role: Role) -> WriteRoute:
    regex = re.sub(r"\{(\w+)\}", r"(?P<\1>[^/]+)", path)
    group = "name" if "{name}" in path else None
    return WriteRoute(method, re.compile(f"^{regex}/?$"), action, role, group)


WRITE_ROUTES = (
    _route("POST", "/v1/terrains", "terrain.create", Role.PLANNER),
    _route("POST", "/v1/plans", "plan.create", Role.PLANNER),
    _route("DELETE", "/v1/plans/{plan_id}", "plan.cancel", Role.PLANNER),
    _route("POST", "/v1/plans/{plan_id}/uploads", "upload.create", Role.OPERATOR),
    _route("POST", "/v1/plans/{plan_id}/replans", "plan.replan", Role.OPERATOR),
    _route("POST", "/v1/vehicles/{name}/commands", "vehicle.command", Role.OPERATOR),
    _route("POST", "/v1/vehicles/{name}/threats", "vehicle.threats", Role.OPERATOR),
)
UNLISTED_WRITE = "write"  # a write route not listed above needs the strongest role


def write_route(method: str, path: str) -> tuple[str, Role, str | None]:
    """The action, required role and vehicle (from the path) of a write request."""
    for route in WRITE_ROUTES:
        if route.method != method:
            continue
        match = route.pattern.match(path)
        if match is not None:
            vehicle = match.group(route.vehicle_group) if route.vehicle_group else None
            return route.action, route.role, vehicle
    return UNLISTED_WRITE, Role.OPERATOR, None


class TokenEntry(BaseModel):
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.@-]+$")
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$", description="hex SHA-256 of the token")
    roles: list[Role] = Field(min_length=1)


class TokensFile(BaseModel):
    tokens: list[TokenEntry]


def hash_token(token: str | bytes) -> str:
    raw = token.encode() if isinstance(token, str) else token
    return hashlib.sha256(raw).hexdigest()


def read_tokens_file(path: Path) -> list[TokenEntry]:
    """The file's tokens; ValueError naming the file and field (never a token) when unusable."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"tokens_file: cannot read {path}: {exc.strerror}") from None
    try:
        data: object = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"tokens_file: {path} is not valid: {exc}") from None
    try:
        entries = TokensFile.model_validate(data).tokens
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(part) for part in first["loc"])
        raise ValueError(f"tokens_file: {path}: {where}: {first['msg']}") from None
    names = [entry.name for entry in entries]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(f"tokens_file: {path}: duplicate names {', '.join(duplicates)}")
    return entries


class TokenBook:
    """Resolves a presented bearer token to its `Principal` (compares hashes in constant time)."""

    def __init__(self, settings: Settings) -> None:
        api_token = settings.api_token
        self._api_token_hash = (
            hash_token(api_token.get_secret_value()) if api_token is not None else None
        )
        self._entries = (
            read_tokens_file(settings.tokens_file) if settings.tokens_file is not None else []
        )

    @property
    def open(self) -> bool:
        """No token configured at all: every request may do everything, as before."""
        return self._api_token_hash is None and not self._entries

    @property
    def reads_need_token(self) -> bool:
        return bool(self._entries)

    def principal(self, token: bytes | None) -> Principal | None:
        """The token's principal; None for a missing or unknown token (unless `open`)."""
        if self.open:
            return Principal(ANONYMOUS, ALL_ROLES)
        if not token:
            return None
        given = hash_token(token)
        found: Principal | None = None
        if self._api_token_hash is not None and hmac.compare_digest(given, self._api_token_hash):
            found = Principal(API_TOKEN_NAME, ALL_ROLES)
        for entry in self._entries:  # every entry is compared: the time does not tell which
            if hmac.compare_digest(given, entry.sha256):
                found = Principal(entry.name, frozenset(entry.roles))
        return found
