"""The operator's page in a real Chromium against a real `gcs-planner serve`: with the mouse,
place start, goal and two threats on the built-in terrain, plan, watch progress and the live
path, read the verdict and the profile, download the mission; keyboard reach and labels; and
with a token on the server, write actions say a token is needed until one is typed."""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from playwright.sync_api import Browser, ConsoleMessage, Page, Request

from tests.web.support import REPO, serve

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]
WAIT_MS = 60_000
TOKEN = "web-test-token"
START_M, GOAL_M = (21500.0, 2500.0), (27500.0, 21000.0)
THREATS_M = [((23200.0, 7200.0), 1100.0), ((24300.0, 12300.0), 1200.0)]
DOC_SCREENSHOT = REPO / "docs" / "images" / "web-plan.png"


@pytest.fixture(scope="module")
def base_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """One server without a token for the tests that need none."""
    with serve(tmp_path_factory.mktemp("web") / "web.sqlite") as url:
        yield url


class Problems:
    """Console errors, page errors, failed requests and HTTP errors seen by a page."""

    def __init__(self, page: Page, expected_statuses: frozenset[int] = frozenset()) -> None:
        self.seen: list[str] = []
        self.expected = expected_statuses
        page.on("console", self._console)
        page.on("pageerror", lambda error: self.seen.append(f"page error: {error}"))
        page.on("requestfailed", self._failed)
        page.on("response", self._response)

    def _console(self, message: ConsoleMessage) -> None:
        if message.type == "error":
            self.seen.append(f"console: {message.text}")

    def _failed(self, request: Request) -> None:
        self.seen.append(f"failed request: {request.method} {request.url} {request.failure}")

    def _response(self, response: Any) -> None:
        if response.status >= 400 and response.status not in self.expected:
            self.seen.append(f"HTTP {response.status}: {response.url}")


def _open(browser: Browser, base_url: str) -> tuple[Page, Problems, Any]:
    context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    page = context.new_page()
    problems = Problems(page)
    page.goto(f"{base_url}/")
    page.wait_for_selector("body[data-ready=all]", timeout=WAIT_MS)
    return page, problems, context


def _to_screen(page: Page, meta: dict[str, Any], x_m: float, y_m: float) -> tuple[float, float]:
    """Local metres -> page pixels, from the terrain image's box and its bounds in metres."""
    box = page.locator("img.leaflet-image-layer").bounding_box()
    assert box is not None
    bounds = meta["bounds_m"]
    fx = (x_m - bounds["x_min"]) / (bounds["x_max"] - bounds["x_min"])
    fy = (bounds["y_max"] - y_m) / (bounds["y_max"] - bounds["y_min"])
    return box["x"] + fx * box["width"], box["y"] + fy * box["height"]


def _place(page: Page, meta: dict[str, Any], tool: str, point: tuple[float, float]) -> None:
    page.get_by_role("button", name=tool).click()
    page.mouse.click(*_to_screen(page, meta, *point))


def _draw_threat(
    page: Page, meta: dict[str, Any], centre: tuple[float, float], radius_m: float
) -> None:
    page.get_by_role("button", name="Draw threat").click()
    x, y = _to_screen(page, meta, *centre)
    edge_x, _ = _to_screen(page, meta, centre[0] + radius_m, centre[1])
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(edge_x, y, steps=6)
    page.mouse.up()


def _field(page: Page, label: str) -> float:
    return float(page.get_by_label(label, exact=True).input_value())


def test_plan_with_the_mouse_and_download_the_mission(
    browser: Browser, base_url: str, tmp_path: Path
) -> None:
    page, problems, context = _open(browser, base_url)
    meta = httpx.get(f"{base_url}/v1/terrains/builtin/jacksboro/hillshade.json").json()
    page.screenshot(path=str(tmp_path / "1-terrain.png"))

    _place(page, meta, "Place start", START_M)
    _place(page, meta, "Place goal", GOAL_M)
    for centre, radius in THREATS_M:
        _draw_threat(page, meta, centre, radius)
    # the clicks landed where they were aimed (within a few pixels' worth of metres)
    tolerance_m = 3 * (meta["bounds_m"]["x_max"] - meta["bounds_m"]["x_min"]) / 800
    assert abs(_field(page, "Start x (m)") - START_M[0]) < tolerance_m
    assert abs(_field(page, "Goal y (m)") - GOAL_M[1]) < tolerance_m
    rows = page.locator("#threat-list .threat")
    assert rows.count() == 2
    radius = float(page.get_by_label("Threat 2 radius (m)").input_value())
    assert abs(radius - THREATS_M[1][1]) < tolerance_m
    page.mouse.move(*_to_screen(page, meta, 25000.0, 15000.0))
    assert "lat 36." in page.locator("#cursor").inner_text()
    page.screenshot(path=str(tmp_path / "2-scenario.png"))

    page.get_by_label("Particles").fill("300")
    page.get_by_label("Iterations").fill("300")
    page.get_by_label("Nodes").fill("10")
    page.get_by_role("button", name="Plan", exact=True).click()
    page.wait_for_function("document.getElementById('plan-progress').value > 0", timeout=WAIT_MS)
    page.wait_for_selector("#convergence polyline", timeout=WAIT_MS)
    page.screenshot(path=str(tmp_path / "3-planning.png"))
    page.wait_for_selector("#verdict.feasible", timeout=WAIT_MS)
    assert "feasible" in page.locator("#verdict").inner_text()
    assert int(page.locator("#map").get_attribute("data-live-paths") or 0) >= 1
    page.wait_for_selector("#profile polyline.profile-path", timeout=WAIT_MS)
    assert page.locator("#profile polyline.profile-terrain").count() == 1
    assert page.locator("#profile circle.profile-waypoint").count() >= 2
    assert page.locator("path.result-path").count() == 1
    numbers = page.locator("#numbers").inner_text()
    for name in ("Length", "Min AGL", "Min threat clearance", "Run time"):
        assert name in numbers

    plan_id = httpx.get(f"{base_url}/v1/plans").json()["items"][0]["id"]
    with page.expect_download() as download_info:
        page.get_by_role("link", name="Download mission.waypoints").click()
    downloaded = Path(download_info.value.path()).read_text()
    served = httpx.get(f"{base_url}/v1/plans/{plan_id}/mission.waypoints").text
    assert downloaded == served
    assert downloaded.startswith("QGC WPL 110")
    page.screenshot(path=str(tmp_path / "4-result.png"))
    if os.environ.get("GCS_PLANNER_UPDATE_SCREENSHOTS") == "1":  # the README's picture
        DOC_SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(DOC_SCREENSHOT))

    # a second plan; selecting both earlier plans overlays their paths
    page.get_by_label("Seed").fill("2")
    page.get_by_label("Iterations").fill("60")
    page.get_by_role("button", name="Plan", exact=True).click()
    page.wait_for_function(
        "document.querySelectorAll('#plan-list li').length === 2", timeout=WAIT_MS
    )
    page.wait_for_selector(
        "#verdict.feasible >> text=/Plan (?!" + plan_id[:8] + ")/", timeout=WAIT_MS
    )
    for box in page.locator("#plan-list input[type=checkbox]").all():
        box.check()
    page.wait_for_function(
        "document.querySelectorAll('path.result-path').length === 2", timeout=WAIT_MS
    )
    page.screenshot(path=str(tmp_path / "5-overlay.png"))
    context.close()
    assert problems.seen == []


UNLABELLED_JS = """() => [...document.querySelectorAll('button, input, select, a[href], summary')]
  .filter((el) => el.offsetParent !== null)
  .filter((el) => {
    const name = el.getAttribute('aria-label') || el.getAttribute('title')
      || (el.labels && [...el.labels].map((l) => l.textContent).join(''))
      || (el.tagName !== 'INPUT' ? el.textContent : '');
    return !name || !name.trim();
  })
  .map((el) => el.outerHTML.slice(0, 80))"""
CONTROLS_JS = """() => [...document.querySelectorAll(`aside button, aside input, aside select,
  aside summary, header input, header button`)]
  .filter((el) => el.offsetParent !== null && !el.disabled)
  .map((el, i) => el.dataset.kbd = String(i)).length"""


def test_every_control_is_labelled_and_reachable_by_keyboard(
    browser: Browser, base_url: str
) -> None:
    page, problems, context = _open(browser, base_url)
    page.get_by_role("button", name="Add threat").click()
    assert page.evaluate(UNLABELLED_JS) == []
    count = page.evaluate(CONTROLS_JS)
    assert count > 30
    reached: set[str] = set()
    for _ in range(count * 2 + 20):
        page.keyboard.press("Tab")
        mark = page.evaluate("() => document.activeElement.dataset.kbd || ''")
        if mark:
            reached.add(mark)
    assert reached == {str(i) for i in range(count)}
    # the map tools work from the keyboard too (Enter presses, Escape leaves the tool)
    page.get_by_role("button", name="Draw threat").focus()
    page.keyboard.press("Enter")
    assert page.get_by_role("button", name="Draw threat").get_attribute("aria-pressed") == "true"
    page.keyboard.press("Escape")
    assert page.get_by_role("button", name="Draw threat").get_attribute("aria-pressed") == "false"
    context.close()
    assert problems.seen == []


def _npy_bytes() -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.full((8, 8), 100.0))
    return buffer.getvalue()


def test_with_a_token_on_the_server_writes_need_it(browser: Browser, tmp_path: Path) -> None:
    with serve(tmp_path / "web.sqlite", token=TOKEN) as base_url:
        page, problems, context = _open(browser, base_url)
        problems.expected = frozenset({401})
        assert "read-only" in page.locator("#access").inner_text()
        page.get_by_role("button", name="Plan", exact=True).click()
        message = page.locator("#message")
        message.wait_for(state="visible", timeout=WAIT_MS)
        assert "token is required" in message.inner_text()
        page.evaluate("() => { document.getElementById('message').hidden = true; }")
        page.get_by_label("Upload DEM").set_input_files(
            {"name": "flat.npy", "mimeType": "application/octet-stream", "buffer": _npy_bytes()}
        )
        page.get_by_label("Cell size (m)").fill("30")
        page.get_by_role("button", name="Upload", exact=True).click()
        message.wait_for(state="visible", timeout=WAIT_MS)
        assert "token is required" in message.inner_text()
        assert httpx.get(f"{base_url}/v1/plans").json()["total"] == 0
        page.screenshot(path=str(tmp_path / "5-token-needed.png"))

        page.get_by_label("API token").fill(TOKEN)
        page.get_by_role("button", name="Use token").click()
        assert "token set" in page.locator("#access").inner_text()
        page.get_by_label("Iterations").fill("2000")
        page.get_by_role("button", name="Plan", exact=True).click()
        page.wait_for_function(
            "document.querySelectorAll('#plan-list li').length === 1", timeout=WAIT_MS
        )
        page.get_by_role("button", name="Cancel").click()
        page.wait_for_selector("#verdict.cancelled", timeout=WAIT_MS)
        plans = httpx.get(f"{base_url}/v1/plans").json()
        assert [item["status"] for item in plans["items"]] == ["cancelled"]
        context.close()
        assert [p for p in problems.seen if "401" not in p] == []


def test_the_page_works_offline_every_request_goes_to_the_service(
    browser: Browser, base_url: str
) -> None:
    context = browser.new_context()
    origins: list[str] = []
    context.on("request", lambda request: origins.append(request.url))
    page = context.new_page()
    page.goto(f"{base_url}/")
    page.wait_for_selector("body[data-ready=all]", timeout=WAIT_MS)
    assert origins
    assert all(url.startswith(base_url) or url.startswith("data:") for url in origins)
    assert json.loads(page.evaluate("() => JSON.stringify(typeof L)")) == "object"
    context.close()


def test_open_edit_and_save_a_scenario_file(browser: Browser, base_url: str) -> None:
    example = REPO / "examples" / "jacksboro.json"
    page, problems, context = _open(browser, base_url)
    page.get_by_label("Open scenario").set_input_files(str(example))
    rows = page.locator("#threat-list .threat")
    rows.nth(5).wait_for(timeout=WAIT_MS)
    assert rows.count() == 6
    page.get_by_label("Threat 3 radius (m)").fill("1500")
    page.get_by_label("Threat 3 radius (m)").press("Tab")
    page.get_by_role("button", name="Delete threat 6").click()
    page.get_by_label("Danger margin (m)").fill("90")
    page.get_by_label("Danger margin (m)").press("Tab")
    with page.expect_download() as download_info:
        page.get_by_role("button", name="Save scenario").click()
    saved = json.loads(Path(download_info.value.path()).read_text())
    expected = json.loads(example.read_text())
    expected["threats"][2]["radius_m"] = 1500
    del expected["threats"][5]
    expected["uav"]["danger_margin_m"] = 90
    assert saved == expected  # fields the page does not show (rally) are kept
    context.close()
    assert problems.seen == []
