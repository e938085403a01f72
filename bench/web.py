"""Web page benchmark: page weight and time to an interactive map in Chromium on loopback.

Starts `gcs-planner serve` (its own temporary database) on a free loopback port and drives
Debian's Chromium (`/usr/bin/chromium`, headless) with Playwright. For `--runs` page loads, each
in a fresh browser context (empty browser cache), it times navigation start -> the map showing
the built-in terrain (`body[data-ready=map]`: Leaflet up and the hillshade image loaded). The
first load is "cold" (the server draws the built-in hillshade); the others are "warm" (the
server keeps its drawing). Page weight: the bytes of HTML, JavaScript and CSS the page loads
(the terrain image and its JSON listed apart). Render lag: with 100 threats and a 40-node,
400-iteration plan (`tests.web.support.crowded_scenario`), each SSE progress event's arrival in
the page -> the next frame after the page drew it (the page's `window.__progressLog`).

Usage: .venv/bin/python bench/web.py [--runs 5]
Prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
from playwright.sync_api import Response, sync_playwright

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.web.support import (  # noqa: E402
    CHROMIUM_ARGS,
    CROWDED_ITERATIONS,
    CROWDED_NODES,
    crowded_scenario,
    ensure_chromium,
    render_lags_ms,
    serve,
)

FINAL_VERDICTS = "#verdict.feasible, #verdict.infeasible, #verdict.failed, #verdict.cancelled"


def _seen(response: Response) -> tuple[str, str]:
    return response.url, _kind(response)


def _kind(response: Response) -> str:
    url = response.url.split("?")[0]
    content_type = response.headers.get("content-type", "")
    if url.endswith("hillshade.png"):
        return "terrain image (png)"
    if url.endswith("hillshade.json"):
        return "terrain geometry (json)"
    for suffix, kind in ((".js", "js"), (".css", "css")):
        if url.endswith(suffix):
            return kind
    if "text/html" in content_type:
        return "html"
    return "other json" if "json" in content_type else "other"


def measure(runs: int) -> tuple[list[float], dict[str, int]]:
    executable = ensure_chromium()
    weights: dict[str, int] = {}
    times_s: list[float] = []
    with (
        tempfile.TemporaryDirectory() as folder,
        serve(Path(folder) / "bench.sqlite") as url,
        sync_playwright() as playwright,
    ):
        browser = playwright.chromium.launch(executable_path=str(executable), args=CHROMIUM_ARGS)
        for run in range(runs):
            context = browser.new_context(viewport={"width": 1400, "height": 900})
            page = context.new_page()
            loaded: list[tuple[str, str]] = []

            def record(response: Response, seen: list[tuple[str, str]] = loaded) -> None:
                seen.append(_seen(response))

            page.on("response", record)
            page.goto(f"{url}/", wait_until="commit")
            page.wait_for_selector("body[data-ready=all]", timeout=60_000)
            elapsed_ms: Any = page.locator("body").get_attribute("data-map-ready-ms")
            times_s.append(float(elapsed_ms) / 1000.0)
            if run == 0:  # the bytes of each file the page loaded, fetched once more
                for address, kind in loaded:
                    if not address.endswith("/events"):
                        size = len(httpx.get(address, timeout=30.0).content)
                        weights[kind] = weights.get(kind, 0) + size
            context.close()
        browser.close()
    return times_s, weights


def measure_render_lag() -> list[float]:
    """Render lags (ms) of one crowded plan's progress events in the page."""
    executable = ensure_chromium()
    with (
        tempfile.TemporaryDirectory() as folder,
        serve(Path(folder) / "bench.sqlite") as url,
        sync_playwright() as playwright,
    ):
        scenario_file = Path(folder) / "crowded.json"
        scenario_file.write_text(json.dumps(crowded_scenario()))
        browser = playwright.chromium.launch(executable_path=str(executable), args=CHROMIUM_ARGS)
        page = browser.new_context(viewport={"width": 1400, "height": 900}).new_page()
        page.goto(f"{url}/")
        page.wait_for_selector("body[data-ready=all]", timeout=60_000)
        page.set_input_files("#scenario-open", str(scenario_file))
        page.get_by_label("Nodes").fill(str(CROWDED_NODES))
        page.get_by_label("Iterations").fill(str(CROWDED_ITERATIONS))
        page.get_by_role("button", name="Plan", exact=True).click()
        page.wait_for_selector(FINAL_VERDICTS, timeout=180_000)
        page.wait_for_function(
            "(window.__progressLog || []).every((e) => e.drawnMs !== null)", timeout=60_000
        )
        log: list[dict[str, Any]] = page.evaluate("window.__progressLog")
        browser.close()
    return render_lags_ms(log)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    started = time.perf_counter()
    times_s, weights = measure(max(args.runs, 2))
    lags_ms = measure_render_lag()
    page_bytes = sum(weights.get(kind, 0) for kind in ("html", "js", "css"))
    print(f"Web page, {platform.node()} ({platform.machine()}), Chromium headless on loopback\n")
    print("| measure | value |")
    print("|---|---|")
    print(f"| page weight: HTML + JS + CSS | {page_bytes / 1024:.1f} KiB |")
    for kind in sorted(weights):
        print(f"| - {kind} | {weights[kind] / 1024:.1f} KiB |")
    print(f"| first render, cold server (built-in terrain drawn) | {times_s[0]:.3f} s |")
    warm = times_s[1:]
    print(f"| first render, warm server: median of {len(warm)} | {statistics.median(warm):.3f} s |")
    print(f"| first render, warm server: max | {max(warm):.3f} s |")
    print(
        f"| progress render lag, 100 threats, 40 nodes ({len(lags_ms)} events): median "
        f"| {statistics.median(lags_ms):.1f} ms |"
    )
    print(f"| progress render lag, 100 threats, 40 nodes: max | {max(lags_ms):.1f} ms |")
    print(f"\n(bench took {time.perf_counter() - started:.1f} s)")


if __name__ == "__main__":
    main()
