"""Every API test runs on both databases: once with the SQLite file in the app's data folder,
once with a PostgreSQL database of its own (`tests.services.api_database_url`, which
`make_settings` uses).

The backend is a module-scoped parameter, and `tmp_path_factory` is overridden here to depend on
it, so each module's app fixtures (built from `tmp_path_factory`/`tmp_path`) are built again for
the second backend instead of being reused from the first.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests import services


@pytest.fixture(scope="module", params=services.BACKENDS)
def api_backend(request: pytest.FixtureRequest) -> Iterator[str]:
    backend: str = request.param
    if backend == "postgresql":
        request.getfixturevalue("postgres_session")  # skips or fails when the server is down
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(services.BACKEND_ENV, backend)
        yield backend


@pytest.fixture(scope="module")
def tmp_path_factory(request: pytest.FixtureRequest, api_backend: str) -> pytest.TempPathFactory:
    factory: pytest.TempPathFactory = request.config._tmp_path_factory  # type: ignore[attr-defined]
    return factory
