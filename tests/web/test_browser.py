"""The fleet, wheel and runs pages in headless Chromium (Playwright), screenshots saved."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from tests.web.conftest import free_port

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture
def server(app):
    import uvicorn

    port = free_port()
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    assert srv.started
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(timeout=30)


@pytest.mark.browser
@pytest.mark.skipif(
    not CHROMIUM.exists(), reason="needs /usr/bin/chromium (apt-get install -y chromium)"
)
def test_pages_in_a_browser(server, tmp_path_factory):
    sync_api = pytest.importorskip("playwright.sync_api", reason="needs the playwright package")
    shots = tmp_path_factory.mktemp("web_screenshots")
    messages: list[str] = []
    outside: list[str] = []
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.on(
                "console",
                lambda m: (
                    messages.append(f"{m.type}: {m.text}")
                    if m.type in ("error", "warning")
                    else None
                ),
            )
            page.on("pageerror", lambda e: messages.append(f"pageerror: {e}"))
            page.on("requestfailed", lambda r: messages.append(f"requestfailed: {r.url}"))
            page.on(
                "request",
                lambda r: (
                    outside.append(r.url) if not r.url.startswith((server, "data:")) else None
                ),
            )
            page.goto(server + "/", wait_until="load")
            rows = page.locator("#fleet-table tbody tr")
            assert rows.count() == 8
            page.screenshot(path=str(shots / "fleet.png"), full_page=True)

            def column(i: int) -> list[str]:
                return [rows.nth(k).locator("td").nth(i).inner_text() for k in range(rows.count())]

            page.click("#fleet-table th[data-key=amp]")
            amps = [float(x) for x in column(3)]
            assert amps == sorted(amps)
            page.click("#fleet-table th[data-key=amp]")
            assert [float(x) for x in column(3)] == sorted(amps, reverse=True)

            days = sorted(
                float(d)
                for d in page.eval_on_selector_all(
                    "#fleet-table tbody tr", "rs => rs.map(r => r.dataset.days)"
                )
            )
            limit = (days[1] + days[2]) / 2
            page.fill("#f-due", f"{limit:.6f}")
            visible = page.locator("#fleet-table tbody tr:visible")
            expected = sum(1 for d in days if d <= limit)
            assert visible.count() == expected == 2
            assert page.inner_text("#shown") == f"{expected} of 8 wheel(s) shown"
            page.fill("#f-due", "")
            page.select_option("#f-train", "T01")
            assert page.locator("#fleet-table tbody tr:visible").count() == 8

            first = rows.nth(0).locator("td a")
            wheel = first.inner_text()
            first.click()
            page.wait_for_url(f"**/wheels/{wheel}")
            page.wait_for_selector("#chart .main-svg")
            assert page.inner_text("h1") == f"Wheel {wheel}"
            n_points = page.locator("#chart .scatterlayer .trace .points path").count()
            assert n_points >= 3  # one point per recording at least for the worst order
            assert page.locator("#chart .shapelayer path").count() == 3  # class thresholds
            page.screenshot(path=str(shots / "wheel.png"), full_page=True)

            page.click("#nav-runs")
            page.wait_for_url("**/runs")
            assert page.locator("#runs-table tbody tr").count() == 1
            assert "broken.h5" in page.inner_text("table.failures")
            page.screenshot(path=str(shots / "runs.png"), full_page=True)
        finally:
            browser.close()
    print(f"screenshots: {shots}")
    assert messages == []
    assert outside == []  # nothing fetched from anywhere but the server
    for name in ("fleet.png", "wheel.png", "runs.png"):
        assert (shots / name).stat().st_size > 10_000
