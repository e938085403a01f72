"""schemathesis against the service's OpenAPI document, calling a real uvicorn server: no 5xx and
every response conforms to the schema (status code, content type, headers, body), on a bounded
number of generated examples per operation.

The schema is read from the app at import (pytest needs it to parametrize); a test checks that the
live `/openapi.json` is that same document.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi import checks as openapi_checks

from gcs_planner.api.main import create_app
from gcs_planner.core.config import Settings
from tests.e2e.support import ServerThread, wait_ready
from tests.gcs_planner.api.support import make_settings

MAX_EXAMPLES = 25
CHECKS = [
    schemathesis.checks.not_a_server_error,
    openapi_checks.status_code_conformance,
    openapi_checks.content_type_conformance,
    openapi_checks.response_headers_conformance,
    openapi_checks.response_schema_conformance,
]
OPENAPI = create_app(Settings(data_dir=Path("/nonexistent/never-opened"))).openapi()
schema = schemathesis.openapi.from_dict(OPENAPI)


@pytest.fixture(scope="module")
def base_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    config = make_settings(
        tmp_path_factory.mktemp("fuzz"),
        max_particles=30,
        max_iterations=10,
        max_nodes=6,
        max_grid_cells=10_000,
        max_upload_bytes=100_000,
    )
    with ServerThread(create_app(config)) as server:
        with httpx.Client(base_url=server.base_url, timeout=10) as client:
            wait_ready(client)  # a 503 from /readyz while workers start is right, but not tested
        yield server.base_url


def test_the_live_document_is_the_one_tested(base_url: str) -> None:
    assert httpx.get(f"{base_url}/openapi.json", timeout=10).json() == OPENAPI


@schema.parametrize()
@settings(max_examples=MAX_EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors_and_no_schema_violations(case: Any, base_url: str) -> None:
    case.call_and_validate(base_url=base_url, checks=CHECKS, timeout=30)
