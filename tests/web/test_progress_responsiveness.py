"""With 100 threats and a 40-node plan the page stays responsive: every progress event the
page receives over SSE is drawn (its frame shown) before the next one arrives or within a
generous bound of its arrival, so no backlog builds up. The page logs each event's arrival
and the frame that showed it in `window.__progressLog`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Browser

from tests.web.support import (
    CROWDED_ITERATIONS,
    CROWDED_NODES,
    CROWDED_THREATS,
    crowded_scenario,
    render_lags_ms,
    serve,
)
from tests.web.test_page import WAIT_MS, Problems

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(240)]
LAG_BOUND_MS = 250.0  # generous: 2 shared cores; a backlog would grow far past it
FINAL = ("feasible", "infeasible", "failed", "cancelled")


def test_progress_events_are_drawn_as_they_arrive_with_100_threats_and_40_nodes(
    browser: Browser, tmp_path: Path
) -> None:
    scenario_file = tmp_path / "crowded.json"
    scenario_file.write_text(json.dumps(crowded_scenario()))
    with serve(tmp_path / "web.sqlite") as url:
        context = browser.new_context(viewport={"width": 1400, "height": 900})
        page = context.new_page()
        problems = Problems(page)
        page.goto(f"{url}/")
        page.wait_for_selector("body[data-ready=all]", timeout=WAIT_MS)
        page.set_input_files("#scenario-open", str(scenario_file))
        page.wait_for_function(
            f"document.querySelectorAll('#threat-list .threat').length === {CROWDED_THREATS}",
            timeout=WAIT_MS,
        )
        page.get_by_label("Nodes").fill(str(CROWDED_NODES))
        page.get_by_label("Iterations").fill(str(CROWDED_ITERATIONS))
        page.get_by_role("button", name="Plan", exact=True).click()
        selector = ", ".join(f"#verdict.{status}" for status in FINAL)
        page.wait_for_selector(selector, timeout=WAIT_MS * 3)
        page.wait_for_function(
            "(window.__progressLog || []).every((e) => e.drawnMs !== null)", timeout=WAIT_MS
        )
        log: list[dict[str, Any]] = page.evaluate("window.__progressLog")
        context.close()

    assert problems.seen == []
    assert len({entry["plan"] for entry in log}) == 1
    assert log[-1]["status"] in FINAL
    iterations = [entry for entry in log if entry["status"] == "running"]
    assert len(iterations) >= 5, log  # the plan's progress did stream to the page
    lags = render_lags_ms(log)
    late = [
        (entry, lag)
        for entry, following, lag in zip(log, [*log[1:], None], lags, strict=True)
        if lag > LAG_BOUND_MS and (following is None or entry["drawnMs"] > following["receivedMs"])
    ]
    assert late == [], late
