"""The clinical workflow end to end in a real headless Chromium: sign in, add a patient, set a limit, run a
session (beyond the limit: refused, naming it; within: stored), see it in the history, open the report."""

import pytest

from tests.app.test_browser import CHROMIUM, browser  # noqa: F401 (the fixture)

playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
uvicorn = pytest.importorskip("uvicorn")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (apt-get install chromium)")


@pytest.fixture
def console(tmp_path):
    from rehabkit.app.server import create_app
    from tests.app.support import serve

    url = f"sqlite:///{tmp_path / 'records.db'}"
    base, stop = serve(create_app(tmp_path / "results", database=url))
    yield base, url
    stop()


def test_sign_in_add_a_patient_set_a_limit_run_a_session_see_the_history_open_the_report(console, browser):  # noqa: F811
    from rehabkit.records import open_database
    from rehabkit.records.accounts import add_account

    base, url = console
    with open_database(url) as db:
        add_account(db, "ben", "ben's long passphrase", display_name="Ben Ortiz", by=None)
    context = browser.new_context(viewport={"width": 1400, "height": 1400})
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{base}/patients")
    page.wait_for_selector("#signin:not(.hidden)")
    assert page.inner_text("#signin-title") == "Sign in"
    # a wrong password: the message, and still the sign-in form
    page.fill("#username", "ben")
    page.fill("#password", "not it at all")
    page.click("#signin-button")
    page.wait_for_selector("#signin-error:not(.hidden)")
    assert page.inner_text("#signin-error") == "wrong username or password"
    page.fill("#password", "ben's long passphrase")
    page.click("#signin-button")
    page.wait_for_selector("#workspace:not(.hidden)")
    assert page.inner_text("header .who") == "Ben Ortiz (therapist)"
    assert "rehabkit_session" not in page.evaluate("document.cookie")  # HttpOnly: no script reads it

    page.fill("#new-identifier", "P-0042")
    page.select_option("#new-side", "left")
    page.click("#add-button")
    page.wait_for_selector("#patient:not(.hidden)")
    assert page.inner_text("#patient-title") == "P-0042"
    assert "affected side: left" in page.inner_text("#patient-facts")

    page.select_option("#limit-quantity", "plantarflexion")
    page.fill("#limit-hard", "12")
    page.fill("#limit-soft", "10")
    page.click("#limit-set")
    page.wait_for_selector("#limits-table td:text('plantarflexion')")
    assert "12" in page.inner_text("#limits-table") and "deg" in page.inner_text("#limits-table")

    # a programme kept in the clinic's library, then chosen from it
    page.fill("#positive_deg", "20")
    page.fill("#repetitions", "1")
    page.fill("#template-name", "one big flexion")
    page.click("#template-save")
    page.wait_for_selector("#session-message.ok")
    assert page.inner_text("#session-message") == 'Saved to the library as "one big flexion".'
    page.fill("#positive_deg", "3")
    page.select_option("#template", "")
    page.select_option("#template", "one big flexion")
    assert page.input_value("#positive_deg") == "20" and page.input_value("#repetitions") == "1"
    # beyond the limit: refused before anything runs, naming it
    page.click("#session-run")
    page.wait_for_selector("#session-message.bad", timeout=60000)
    assert "plantarflexion" in page.inner_text("#session-message")
    assert page.is_visible("#no-sessions")
    # within it: the session runs on the model and is stored
    page.fill("#positive_deg", "8")
    page.fill("#negative_deg", "5")
    page.click("#session-run")
    page.wait_for_selector("#session-message.ok", timeout=600000)
    assert page.inner_text("#session-message").startswith("Completed")
    assert "Stored as session" in page.inner_text("#session-message")
    rows = page.locator("#history tbody tr")
    assert rows.count() == 1
    row = rows.nth(0).inner_text()
    assert "ben" in row and "completed" in row and "plantarflexion 8." in row
    page.wait_for_selector("#progress-plot .main-svg")

    # the patient's simulated ankle kept, assessed and stored; the measures in the table
    assert page.is_visible("#no-assessments")
    page.select_option("#ankle-model", "stiff")
    page.uncheck("#assess-spasticity")
    page.click("#assess-run")
    page.wait_for_selector("#assess-message.ok", timeout=600000)
    assert page.inner_text("#assess-message") == "Stored as assessment 1."
    table = page.inner_text("#assessments")
    assert "plantarflexion range (deg)" in table and "14.9" in table

    page.click("#report")
    page.wait_for_selector("#report-links a", timeout=120000)
    with context.expect_page() as opened:
        page.click("#report-links a:text('Open the report')")
    report = opened.value
    report.wait_for_load_state()
    text = report.inner_text("body")
    assert "P-0042" in text and "plantarflexion" in text.lower()

    page.click("#signout")
    page.wait_for_selector("#signin:not(.hidden)")
    assert page.request.get(f"{base}/api/patients").status == 401  # signed out: the data is gone with the session
    assert errors == []
    context.close()


def test_the_first_administrator_is_made_on_the_page_when_no_account_exists(console, browser):  # noqa: F811
    base, url = console
    page = browser.new_page()
    page.goto(f"{base}/patients")
    page.wait_for_selector("#setup-help:not(.hidden)")
    assert page.inner_text("#signin-title") == "Make the first administrator"
    page.fill("#username", "root")
    page.fill("#display_name", "Clinic administrator")
    page.fill("#password", "short")
    page.click("#signin-button")
    page.wait_for_selector("#signin-error:not(.hidden)")
    assert "at least 10" in page.inner_text("#signin-error")
    page.fill("#password", "the first long passphrase")
    page.click("#signin-button")
    page.wait_for_selector("#workspace:not(.hidden)")
    assert page.inner_text("header .who") == "Clinic administrator (administrator)"
    page.close()
