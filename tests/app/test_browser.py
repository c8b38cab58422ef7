"""End to end in a real headless Chromium (Debian's ``chromium``, driven by Playwright): the therapy page."""

import shutil
import socket
import threading
import time

import pytest

playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
uvicorn = pytest.importorskip("uvicorn")

CHROMIUM = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium")
                 if p and shutil.which(p)), None)  # fmt: skip
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (apt-get install chromium)")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from rehabkit.app.server import create_app

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    config = uvicorn.Config(create_app(tmp_path_factory.mktemp("console")), host="127.0.0.1", port=port,
                            log_level="warning")  # fmt: skip
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    t0 = time.time()
    while not srv.started:
        if time.time() - t0 > 30:
            raise RuntimeError("the console did not start")
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(timeout=10)


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


def test_therapy_form_validates_runs_and_plots(server, browser):
    page = browser.new_page(viewport={"width": 1400, "height": 1400})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server}/therapy")
    page.wait_for_selector("#validation.ok", timeout=30000)
    # live validation: beyond the range of motion, the run button is disabled and the limit is named
    page.fill("#positive_deg", "60")
    page.wait_for_selector("#validation.bad", timeout=15000)
    assert "45.8" in page.inner_text("#validation") and page.is_disabled("#run")
    page.fill("#positive_deg", "25")
    page.fill("#repetitions", "1")
    page.select_option("#plant", "mujoco")
    page.wait_for_selector("#validation.ok", timeout=15000)
    page.click("#run")
    for plot in ("#plot-tracking", "#plot-angles", "#plot-voltage", "#plot-forces", "#view3d"):
        page.wait_for_selector(f"{plot} .main-svg", timeout=120000)
    assert "100 %" in page.inner_text(".progress-label")
    assert page.inner_text("#outcome.ok").startswith("Completed")  # the headline, green
    assert "max_constraint_violation_m" in page.inner_text("#metrics")
    links = page.locator("#downloads a")
    assert links.count() == 2 and {links.nth(i).inner_text() for i in range(2)} == {"timeseries.csv", "programme.toml"}
    page.click("text=Play")  # the 3D view animates
    page.wait_for_timeout(500)
    assert page.inner_text("#view3d + div span") != "t = 0.00 s"
    assert errors == []


def test_design_and_biped_pages(server, browser):
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server}/design")
    page.wait_for_function("document.getElementById('b_mm').value !== ''", timeout=15000)
    page.fill("#grid", "31")
    page.click("#map")
    page.wait_for_selector("#plot-det-a .main-svg", timeout=60000)
    page.click("#fk")
    page.wait_for_selector("#assembly table", timeout=60000)
    assert "working mode" in page.inner_text("#assembly")
    page.goto(f"{server}/biped")
    page.fill("#cycles", "0.25")
    page.click("#run")
    page.wait_for_selector("#stick .main-svg", timeout=120000)
    page.wait_for_selector("#plot-angles .main-svg", timeout=10000)
    metrics = page.inner_text("#metrics")
    assert "gait" in metrics and "max_abs_error_deg right_hip" in metrics
    assert errors == []
