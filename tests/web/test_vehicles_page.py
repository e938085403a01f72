"""The page's vehicle panel against a real mock autopilot: link status, uploading the shown plan
with its read-back verdict, commands behind a confirmation, the live position on the map, and a
threat reported on the route ahead: the re-plan's route is drawn and the vehicle flies it, clear
of the threat."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from playwright.sync_api import Browser, Dialog, Locator, Page

from gcs_planner.planning.geometry import point_segment_distance
from mission.geodesy import LocalFrame
from tests.web.support import mock_vehicle, serve
from tests.web.test_page import WAIT_MS, Problems

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]
HOME = "36.4685382,-84.1738671,389.5"  # the built-in scenario's start
AHEAD_FRACTION = 0.6  # of the planned path's points: far ahead of a vehicle just airborne
THREAT_RADIUS_M = 300.0


def _threat_ahead(url: str) -> tuple[float, float]:
    """A point on the latest plan's path well ahead of a vehicle that has just taken off."""
    latest = httpx.get(f"{url}/v1/plans?limit=1", timeout=30.0).json()["items"][0]["id"]
    plan = httpx.get(f"{url}/v1/plans/{latest}", timeout=30.0).json()
    path: list[list[float]] = plan["report"]["path_local"]
    x_m, y_m = path[int(len(path) * AHEAD_FRACTION)][:2]
    return x_m, y_m


def _position(card: Locator) -> str:
    """The lat, lon part of the vehicle's state line."""
    text: str = card.locator("p.vehicle-state").inner_text()
    return next(part for part in text.split(" · ") if part.count(",") == 2)


def _report_threat_ahead(page: Page, card: Locator, url: str) -> None:
    group = card.get_by_role("group", name="Report a threat to sim")
    map_box: Any = page.locator("#map").bounding_box()
    centre = (map_box["x"] + map_box["width"] / 2, map_box["y"] + map_box["height"] / 2)
    group.get_by_role("button", name="Draw on map").click()
    page.mouse.move(*centre)
    page.mouse.down()
    page.mouse.move(centre[0] + 40, centre[1], steps=4)
    page.mouse.up()
    drawn_radius = float(group.get_by_label("threat radius (m)").input_value())
    assert drawn_radius > 0 and group.get_by_label("threat x (m)").input_value() != "0"

    x_m, y_m = _threat_ahead(url)
    group.get_by_label("threat x (m)").fill(f"{x_m:.0f}")
    group.get_by_label("threat y (m)").fill(f"{y_m:.0f}")
    group.get_by_label("threat radius (m)").fill(f"{THREAT_RADIUS_M:.0f}")
    group.get_by_role("button", name="Report a threat").click()
    group.get_by_text("re-planning: plan").wait_for(timeout=WAIT_MS)
    page.wait_for_selector("#map[data-replan-paths='1'] path.replan-path", timeout=WAIT_MS)
    page.wait_for_selector("path.replan-threat", timeout=WAIT_MS)
    group.get_by_text("feasible: rerouted").wait_for(timeout=WAIT_MS)
    before = _position(card)
    page.wait_for_function(
        "(before) => !document.querySelector('#vehicles p.vehicle-state').textContent"
        ".includes(before)",
        arg=before,
        timeout=WAIT_MS,
    )  # the vehicle keeps moving (its marker follows this state) after the re-plan
    _assert_the_vehicle_flies_the_new_route(url, (x_m, y_m))


def _assert_the_vehicle_flies_the_new_route(url: str, threat_m: tuple[float, float]) -> None:
    """For a few seconds after the re-plan, every position the service tracks is on the newest
    plan's (the re-plan's) path and outside the reported threat's collision zone."""
    newest = httpx.get(f"{url}/v1/plans?limit=1", timeout=30.0).json()["items"][0]["id"]
    replan = httpx.get(f"{url}/v1/plans/{newest}", timeout=30.0).json()
    assert replan["report"]["outcome"] == "rerouted"
    route = np.array(replan["report"]["path_local"])[:, :2]
    origin = replan["request"]["scenario"]["origin"]
    frame = LocalFrame(origin["lat_deg"], origin["lon_deg"])
    since_s = time.time()
    time.sleep(3.0)
    points = httpx.get(
        f"{url}/v1/vehicles/sim/track", params={"since_s": since_s}, timeout=30.0
    ).json()["points"]
    assert len(points) > 5
    x_m, y_m = frame.to_local([p["lat_deg"] for p in points], [p["lon_deg"] for p in points])
    off_route_m = point_segment_distance(
        route[:-1, 0][None, :], route[:-1, 1][None, :], route[1:, 0][None, :],
        route[1:, 1][None, :], np.asarray(x_m)[:, None], np.asarray(y_m)[:, None],
    ).min(axis=1)  # fmt: skip
    assert off_route_m.max() < 30.0, off_route_m.max()
    gap_m = np.hypot(np.asarray(x_m) - threat_m[0], np.asarray(y_m) - threat_m[1])
    assert gap_m.min() > THREAT_RADIUS_M, gap_m.min()


def test_upload_command_and_follow_a_vehicle(browser: Browser, tmp_path: Path) -> None:
    with (
        mock_vehicle(HOME) as vehicle_url,
        serve(tmp_path / "web.sqlite", extra_args=["--vehicle", f"sim={vehicle_url}"]) as url,
    ):
        context = browser.new_context(viewport={"width": 1400, "height": 900})
        page = context.new_page()
        problems = Problems(page)
        answers: list[bool] = []

        def confirm(dialog: Dialog) -> None:
            accept = not answers or answers.pop(0)
            (dialog.accept if accept else dialog.dismiss)()

        page.on("dialog", confirm)
        page.goto(f"{url}/")
        page.wait_for_selector("body[data-ready=all]", timeout=WAIT_MS)
        card = page.get_by_role("region", name="Vehicle sim")
        card.get_by_text("link: open").wait_for(timeout=WAIT_MS)

        page.get_by_label("Particles").fill("100")
        page.get_by_label("Iterations").fill("60")
        page.get_by_role("button", name="Plan", exact=True).click()
        page.wait_for_selector("#verdict.feasible", timeout=WAIT_MS)
        card.get_by_role("button", name="Upload shown plan").click()
        card.get_by_text("verified: read-back matches").wait_for(timeout=WAIT_MS)

        message = page.locator("#message")
        answers.append(False)  # the operator declines: nothing is sent
        card.get_by_role("button", name="land", exact=True).click()
        assert message.is_hidden()
        for command in ("arm", "start"):
            card.get_by_role("button", name=command, exact=True).click()
            page.wait_for_function(
                f"document.getElementById('message').textContent.includes('{command} ACCEPTED')",
                timeout=WAIT_MS,
            )
        card.get_by_text("AUTO").wait_for(timeout=WAIT_MS)
        page.wait_for_selector(".vehicle-icon", timeout=WAIT_MS)
        page.wait_for_selector("path.vehicle-trail", timeout=WAIT_MS)
        _report_threat_ahead(page, card, url)
        page.screenshot(path=str(tmp_path / "vehicle.png"))
        context.close()
        assert problems.seen == []
