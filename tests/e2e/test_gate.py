"""The request gate over real sockets: what is refused is refused from the headers, before the
body is read; refusals are JSON naming the limit; OPTIONS lists every method; /docs is local.

Raw sockets send a request's headers and withhold its body: a server that waited for the body
would never answer, and the read would time out.
"""

from __future__ import annotations

import io
import re
import socket
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest
import tifffile

from gcs_planner.api.gate import JSON_BODY_LIMIT_BYTES
from gcs_planner.api.main import create_app
from tests.e2e.support import ServerThread, wait_ready
from tests.gcs_planner.api.support import make_settings, plan_body

pytestmark = pytest.mark.e2e
TOKEN = "gate-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
READ_TIMEOUT_S = 10.0
WITHHELD_BYTES = 65_000_000  # announced, never sent


@pytest.fixture(scope="module")
def base_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    settings = make_settings(tmp_path_factory.mktemp("gate"), api_token=TOKEN)
    with ServerThread(create_app(settings)) as server:
        with httpx.Client(base_url=server.base_url, timeout=30.0) as client:
            wait_ready(client)
        yield server.base_url


@pytest.fixture(scope="module")
def client(base_url: str) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=base_url, timeout=30.0) as http:
        yield http


def headers_only(base_url: str, request_line: str, headers: dict[str, str]) -> tuple[int, Any]:
    """Send a request's headers but not its body; (status, JSON body) of the answer."""
    host, port = base_url.removeprefix("http://").split(":")
    lines = [request_line, f"Host: {host}", *(f"{k}: {v}" for k, v in headers.items())]
    with socket.create_connection((host, int(port)), timeout=READ_TIMEOUT_S) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        answer = b""
        while b"\r\n\r\n" not in answer:
            chunk = sock.recv(65536)  # raises TimeoutError when the server waits for the body
            if not chunk:
                break
            answer += chunk
        head, _, body = answer.partition(b"\r\n\r\n")
        length = int(re.search(rb"(?i)content-length: (\d+)", head).group(1))  # type: ignore[union-attr]
        while len(body) < length:
            chunk = sock.recv(65536)
            if not chunk:
                break
            body += chunk
    status = int(head.split(b" ", 2)[1])
    return status, httpx.Response(status, content=body).json()


def test_a_write_without_the_token_is_refused_before_its_body(base_url: str) -> None:
    status, body = headers_only(
        base_url,
        "POST /v1/plans HTTP/1.1",
        {"Content-Type": "application/json", "Content-Length": str(WITHHELD_BYTES)},
    )
    assert status == 401 and "Bearer" in body["detail"]


def test_a_json_body_over_the_limit_is_refused_from_its_length(base_url: str) -> None:
    status, body = headers_only(
        base_url,
        "POST /v1/plans HTTP/1.1",
        {**AUTH, "Content-Type": "application/json", "Content-Length": str(WITHHELD_BYTES)},
    )
    assert status == 413
    assert f"limit of {JSON_BODY_LIMIT_BYTES} bytes" in body["detail"]
    assert "POST /v1/terrains" in body["detail"]


def test_an_upload_over_the_limit_is_a_json_413_naming_it(base_url: str) -> None:
    status, body = headers_only(
        base_url,
        "POST /v1/terrains HTTP/1.1",
        {**AUTH, "Content-Type": "multipart/form-data; boundary=x", "Content-Length": "9000000"},
    )
    assert status == 413 and "max_upload_bytes=2000000" in body["detail"]


def test_a_streamed_json_body_is_cut_off_at_the_limit(client: httpx.Client) -> None:
    sent = 0

    def chunks() -> Iterator[bytes]:  # no Content-Length: chunked transfer encoding
        nonlocal sent
        while sent < 8 * JSON_BODY_LIMIT_BYTES:
            sent += 65536
            yield b" " * 65536

    response = client.post(
        "/v1/plans", content=chunks(), headers={**AUTH, "Content-Type": "application/json"}
    )
    assert response.status_code == 413, response.text
    assert f"limit of {JSON_BODY_LIMIT_BYTES} bytes" in response.json()["detail"]
    assert client.get("/healthz").json() == {"status": "ok"}


def test_a_json_body_within_the_limit_is_planned(client: httpx.Client) -> None:
    response = client.post("/v1/plans", json=plan_body(), headers=AUTH)
    assert response.status_code == 202, response.text


def test_options_lists_every_method_of_the_path(client: httpx.Client) -> None:
    for path, allowed in (
        ("/v1/plans", "GET, OPTIONS, POST"),
        ("/v1/plans/some-id", "DELETE, GET, OPTIONS"),
        ("/v1/plans/some-id/uploads", "OPTIONS, POST"),
        ("/v1/terrains", "OPTIONS, POST"),
        ("/healthz", "GET, OPTIONS"),
    ):
        response = client.options(path)
        assert (response.status_code, response.headers["allow"]) == (204, allowed), path
    response = client.put("/v1/plans", headers=AUTH)
    assert response.status_code == 405 and response.headers["allow"] == "GET, OPTIONS, POST"
    assert "PUT is not allowed" in response.json()["detail"]


def test_docs_load_only_local_assets(client: httpx.Client) -> None:
    page = client.get("/docs")
    assert page.status_code == 200
    assert "http://" not in page.text and "https://" not in page.text
    assets = re.findall(r"""(?:src|href)=["']([^"']+)["']""", page.text)
    assert {"/docs/assets/swagger-ui-bundle.js", "/docs/assets/swagger-ui.css"} <= set(assets)
    for url in [*assets, "/openapi.json", "/docs/oauth2-redirect"]:
        assert url.startswith("/") and not url.startswith("//")
        assert client.get(url).status_code == 200, url
    script = client.get("/docs/assets/swagger-ui-bundle.js")
    assert "javascript" in script.headers["content-type"] and len(script.content) > 100_000


def tiff_bomb() -> bytes:
    """6000 x 6000 cells (288 MB as float64) in a few kB, its tiles garbage: a server that
    decoded it would fail on the data (or run out of memory); its header suffices to refuse."""
    tile = np.zeros((512, 512), dtype=np.float32)
    buffer = io.BytesIO()
    tifffile.imwrite(
        buffer,
        (tile for _ in range(12 * 12)),
        shape=(6000, 6000),
        dtype=np.float32,
        tile=(512, 512),
        compression="zlib",
    )
    data = bytearray(buffer.getvalue())
    with tifffile.TiffFile(io.BytesIO(bytes(data))) as tif:
        page = tif.pages[0]
        for offset, count in zip(page.dataoffsets, page.databytecounts, strict=True):  # type: ignore[union-attr]
            data[offset : offset + count] = b"\xff" * count
    return bytes(data)


def test_a_tiff_bomb_is_refused_from_its_header(client: httpx.Client) -> None:
    bomb = tiff_bomb()
    assert len(bomb) < 1_000_000
    response = client.post(
        "/v1/terrains", files={"file": ("bomb.tif", bomb)}, data={"cell_size_m": "5"}, headers=AUTH
    )
    assert response.status_code == 413, response.text
    assert response.json() == {
        "detail": "the grid has 36000000 cells, over the limit max_grid_cells=250000"
    }
    assert client.get("/healthz").json() == {"status": "ok"}
