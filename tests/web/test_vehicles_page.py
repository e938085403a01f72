"""The page's vehicle panel against a real mock autopilot: link status, uploading the shown plan
with its read-back verdict, commands behind a confirmation, and the live position on the map."""

from __future__ import annotations

from pathlib import Path

import pytest
from playwright.sync_api import Browser, Dialog

from tests.web.support import mock_vehicle, serve
from tests.web.test_page import WAIT_MS, Problems

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]
HOME = "36.4685382,-84.1738671,389.5"  # the built-in scenario's start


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
        page.screenshot(path=str(tmp_path / "vehicle.png"))
        context.close()
        assert problems.seen == []
