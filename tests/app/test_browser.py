"""End to end in a real headless Chromium (Debian's ``chromium``, driven by Playwright): the therapy page."""

import shutil

import pytest

playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
uvicorn = pytest.importorskip("uvicorn")

CHROMIUM = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium")
                 if p and shutil.which(p)), None)  # fmt: skip
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (apt-get install chromium)")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from rehabkit.app.server import create_app
    from tests.app.support import serve

    base, stop = serve(create_app(tmp_path_factory.mktemp("console")))
    yield base
    stop()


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


def _jobs(server):
    """The ids and kinds of the jobs the console remembers (its jobs API)."""
    import json
    import urllib.request

    with urllib.request.urlopen(f"{server}/api/jobs", timeout=30) as r:
        return {j["id"]: j["kind"] for j in json.loads(r.read())["jobs"]}


def _therapy_page(server, browser):
    page = browser.new_page(viewport={"width": 1400, "height": 1400})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server}/therapy")
    page.wait_for_selector("#validation.ok", timeout=30000)
    return page, errors


def _run_to_the_end(page):
    """Press Run and wait until the job has ended and the button is enabled again (the page's state after a job)."""
    page.click("#run")
    page.wait_for_function("!document.getElementById('run').disabled && "
                           "document.querySelector('.progress-label').textContent.startsWith('100 %') && "
                           "!document.getElementById('outcome').classList.contains('hidden')",
                           timeout=120000)  # fmt: skip


def test_run_pressed_again_while_a_validation_is_in_flight_starts_one_job(server, browser):
    """A double press of Run, and one more when the pending validation answers: one job (the button stays disabled
    from the press to the job's end, whatever the validation says)."""
    page, errors = _therapy_page(server, browser)
    before = set(_jobs(server))
    held_validations, submissions, holding = [], [], [True]

    def hold(routes):
        return lambda route: routes.append(route) if holding[0] else route.continue_()

    page.route("**/api/ankle/validate", hold(held_validations))  # in flight until released
    page.route("**/api/ankle/therapy", hold(submissions))  # not accepted yet either
    page.fill("#repetitions", "2")  # the form changed: a validation will be asked
    page.wait_for_timeout(400)  # (its debounce is 250 ms)
    assert held_validations, "the change asked for no validation"
    box = page.locator("#run").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.dblclick(x, y)  # real mouse presses: they go to the button whether or not it is enabled
    page.wait_for_timeout(300)
    assert len(submissions) == 1 and page.is_disabled("#run")
    for route in held_validations:  # the validation answers "ok" while the submission is pending
        route.continue_()
    held_validations.clear()
    page.wait_for_timeout(500)
    assert page.inner_text("#validation").startswith("OK")
    disabled_while_pending = page.is_disabled("#run")
    page.mouse.click(x, y)  # pressed again
    page.wait_for_timeout(300)
    holding[0] = False
    for route in submissions + held_validations:
        route.continue_()
    page.wait_for_selector("#outcome.ok", timeout=120000)
    page.wait_for_function("!document.getElementById('run').disabled", timeout=30000)  # enabled at the job's end
    new = {i: k for i, k in _jobs(server).items() if i not in before}
    assert len(submissions) == 1 and list(new.values()) == ["ankle-therapy"], (len(submissions), new)
    assert disabled_while_pending
    assert errors == []


def test_a_safety_stop_is_a_warning_not_a_finish(server, browser):
    page, errors = _therapy_page(server, browser)
    page.fill("#repetitions", "1")
    page.select_option("#inject_fault", "emergency-stop@2")
    page.wait_for_function("document.getElementById('validation').textContent.startsWith('OK') && "
                           "!document.getElementById('run').disabled", timeout=15000)  # fmt: skip
    _run_to_the_end(page)
    outcome = page.locator("#outcome")
    assert outcome.get_attribute("class").split() == ["msg", "warn"]  # not the green "ok", not a red error
    assert page.inner_text("#outcome strong") == "Stopped: emergency-stop, category 1, at t = 2.000 s"
    assert "the emergency stop was pressed" in page.inner_text("#outcome")
    background = outcome.evaluate("el => getComputedStyle(el).backgroundColor")
    assert background not in ("rgb(232, 246, 238)", "rgb(253, 236, 234)")  # style.css's green "ok" and red "bad"
    assert "stopped: emergency-stop" in page.inner_text(".progress-label")  # not "100 % done"
    assert "warn" in page.get_attribute(".progress", "class")
    # the next session, completed, is green again
    page.select_option("#inject_fault", "")
    page.wait_for_function("!document.getElementById('run').disabled", timeout=15000)
    _run_to_the_end(page)
    assert page.locator("#outcome.ok").inner_text().startswith("Completed")
    assert page.locator("#outcome strong").count() == 0 and "warn" not in page.get_attribute(".progress", "class")
    assert errors == []


def test_a_rerun_replaces_the_play_control(server, browser):
    page, errors = _therapy_page(server, browser)
    page.fill("#repetitions", "1")
    page.wait_for_function("!document.getElementById('run').disabled", timeout=15000)
    _run_to_the_end(page)
    page.click("#results button:text-is('Play')")  # playing when the next run replaces it
    _run_to_the_end(page)
    assert page.locator("#results button:text-is('Play'), #results button:text-is('Pause')").count() == 1
    assert page.locator("#view3d + div button").inner_text() == "Play"  # the new control, not playing
    label = page.inner_text("#view3d + div span")
    page.wait_for_timeout(400)
    assert page.inner_text("#view3d + div span") == label == "t = 0.00 s"  # the old timer does not drive it
    assert errors == []


def test_the_api_page_renders_offline(server, browser):
    """/api/docs in Chromium with every request off this server refused: Swagger UI renders the API."""
    page = browser.new_page()
    outside = []

    def gate(route):
        if route.request.url.startswith(server + "/"):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    page.route("**/*", gate)
    page.goto(f"{server}/api/docs")
    page.wait_for_selector(".swagger-ui .opblock", timeout=30000)
    assert "/api/ankle/therapy" in page.inner_text(".swagger-ui")
    assert outside == []


def test_the_pages_load_nothing_from_outside(server, browser):
    """Every page, with every request off this server refused: nothing is asked from outside, nothing breaks."""
    for path in ("/", "/therapy", "/design", "/biped", "/shoulder", "/api/docs"):
        page = browser.new_page()
        outside, errors = [], []
        page.on("pageerror", lambda e, errors=errors: errors.append(str(e)))
        page.on("request", lambda r, outside=outside: None if r.url.startswith(server + "/") else outside.append(r.url))
        page.route("**/*", lambda route: route.continue_() if route.request.url.startswith(server + "/")
                   else route.abort())  # fmt: skip
        page.goto(f"{server}{path}", wait_until="networkidle")
        assert outside == [] and errors == [], (path, outside, errors)
        page.close()


def test_picking_another_shoulder_solution_replaces_the_play_control(server, browser):
    page = browser.new_page(viewport={"width": 1400, "height": 1200})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server}/shoulder")
    page.fill("#seed", "1")
    page.fill("#n_starts", "8")
    page.click("#run")
    page.wait_for_selector("tr.solution", timeout=120000)
    rows = page.locator("tr.solution")
    assert rows.count() >= 2
    for k in range(min(3, rows.count())):
        rows.nth(k).click()
    assert page.locator("#results button:text-is('Play')").count() == 1
    assert errors == []


def test_a_resistive_session_and_an_assessment_from_their_pages(server, browser):
    """The therapy page's therapy mode (the spring asked for only in the resistive mode, the commanded pose plotted),
    and the assessment page's ranges against the simulated patient's."""
    page = browser.new_page(viewport={"width": 1400, "height": 1400})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server}/therapy")
    page.wait_for_selector("#validation.ok", timeout=30000)
    assert not page.is_visible("#stiffness_nm_per_rad")
    page.select_option("#therapy_mode", "resistive")
    assert page.is_visible("#stiffness_nm_per_rad")
    page.fill("#stiffness_nm_per_rad", "60")
    page.select_option("#simulated_patient", "stiff")
    page.fill("#positive_deg", "10")
    page.fill("#negative_deg", "10")
    page.fill("#repetitions", "1")
    page.wait_for_selector("#validation.ok", timeout=15000)
    page.click("#run")
    page.wait_for_selector("#plot-angles .main-svg", timeout=120000)
    assert "commanded (admittance)" in page.inner_text("#plot-angles")
    assert "psi_x_felt_stiffness_Nm_per_rad" in page.inner_text("#metrics")

    page.goto(f"{server}/assessment")
    page.select_option("#simulated_patient", "stiff")
    page.uncheck("#spasticity")
    page.click("#run")
    page.wait_for_selector("#results:not(.hidden)", timeout=300000)
    ranges = page.inner_text("#ranges")
    assert "plantarflexion" in ranges and "14.9" in ranges
    page.wait_for_function("document.getElementById('rom-plot').naturalWidth > 0", timeout=30000)
    assert errors == []
