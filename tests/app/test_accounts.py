"""The console with accounts: signing in, CSRF, the login rate limit, roles, and patient data behind a login, on
both databases (SQLite, and the PostgreSQL server .ci/run starts)."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from rehabkit.app.accounts import CSRF_HEADER, MAX_FAILURES, SESSION_COOKIE
from rehabkit.app.server import create_app
from rehabkit.records import open_database
from rehabkit.records.accounts import add_account

ADMIN = ("ana", "ana's long passphrase")
THERAPIST = ("ben", "ben's long passphrase")
LOCAL = ("127.0.0.1", 50000)


@pytest.fixture
def accounts(db_url):
    """An administrator and a therapist, made as ``rehabkit account add`` makes them."""
    with open_database(db_url) as db:
        ana = add_account(db, *ADMIN, role="administrator", by=None)
        add_account(db, *THERAPIST, by=ana)
    return db_url


def _console(tmp_path, db_url, **kw):
    return TestClient(create_app(tmp_path / "results", database=db_url, **kw), client=LOCAL)


def sign_in(client, who) -> dict:
    r = client.post("/api/auth/login", json={"username": who[0], "password": who[1]})
    assert r.status_code == 200, r.text
    state = r.json()
    client.headers[CSRF_HEADER] = state["csrf"]
    return state


PATIENT_ENDPOINTS = [
    ("GET", "/api/patients", None),
    ("POST", "/api/patients", {"identifier": "P-1"}),
    ("GET", "/api/patients/P-1", None),
    ("PATCH", "/api/patients/P-1", {"notes": "x"}),
    ("DELETE", "/api/patients/P-1", None),
    ("PUT", "/api/patients/P-1/limits/dorsiflexion", {"hard": 15}),
    ("DELETE", "/api/patients/P-1/limits/dorsiflexion", None),
    ("GET", "/api/patients/P-1/sessions", None),
    ("GET", "/api/patients/P-1/sessions/1", None),
    ("POST", "/api/patients/P-1/sessions", {"repetitions": 1}),
    ("POST", "/api/patients/P-1/report", None),
    ("GET", "/api/patients/P-1/assessments", None),
    ("POST", "/api/patients/P-1/assessments", {"spasticity": False}),
    ("GET", "/api/patients/P-1/model", None),
    ("PUT", "/api/patients/P-1/model", {"builtin": "stiff"}),
    ("GET", "/api/accounts", None),
    ("POST", "/api/accounts", {"username": "cai", "password": "a long passphrase"}),
    ("DELETE", "/api/accounts/ben", None),
    ("GET", "/api/programmes", None),
    ("POST", "/api/programmes", {"name": "gentle"}),
    ("DELETE", "/api/programmes/gentle", None),
]


def test_every_patient_and_account_endpoint_is_listed_here():
    app = create_app("unused-results", database="sqlite:///unused.db")
    routes = {(m, r.path) for r in app.routes for m in getattr(r, "methods", ()) if
              r.path.startswith(("/api/patients", "/api/accounts", "/api/programmes"))}  # fmt: skip
    listed = {(m, p.replace("P-1", "{identifier}").replace("dorsiflexion", "{quantity}")
               .replace("sessions/1", "sessions/{number}").replace("accounts/ben", "accounts/{username}")
               .replace("programmes/gentle", "programmes/{name}"))
              for m, p, _ in PATIENT_ENDPOINTS}  # fmt: skip
    assert routes == listed


def test_every_patient_endpoint_refuses_an_anonymous_request(tmp_path, accounts):
    with _console(tmp_path, accounts) as c:
        for method, path, body in PATIENT_ENDPOINTS:
            r = c.request(method, path, json=body)
            assert r.status_code == 401, (method, path, r.status_code, r.text)
            assert "sign in" in r.json()["detail"]
        # a made-up cookie is nobody
        c.cookies.set(SESSION_COOKIE, "x" * 43)
        assert c.get("/api/patients").status_code == 401


def test_signing_in_sets_an_httponly_samesite_cookie_and_the_session_survives_a_restart(tmp_path, accounts):
    with _console(tmp_path, accounts) as c:
        r = c.post("/api/auth/login", json={"username": "ANA", "password": ADMIN[1]})
        assert r.status_code == 200 and r.json()["signed_in"]["role"] == "administrator"
        cookie = r.headers["set-cookie"]
        assert cookie.startswith(f"{SESSION_COOKIE}=") and "HttpOnly" in cookie and "SameSite=strict" in cookie
        assert "Path=/" in cookie and "Secure" not in cookie  # http here; https sets Secure
        token, csrf = c.cookies[SESSION_COOKIE], r.json()["csrf"]
    with open_database(accounts) as db, db.reading() as s:  # only the token's hash is kept
        from sqlalchemy import text

        kept = [row[0] for row in s.execute(text("SELECT token_hash FROM logins"))]
        assert token not in kept and len(kept) == 1 and len(kept[0]) == 64
    with _console(tmp_path, accounts) as again:  # a new console process on the same database
        again.cookies.set(SESSION_COOKIE, token)
        state = again.get("/api/auth/state").json()
        assert state["signed_in"]["username"] == "ana" and state["csrf"] == csrf
        assert again.get("/api/patients").status_code == 200


def test_a_wrong_password_is_401_without_saying_which_part_was_wrong_and_the_sixth_is_429(tmp_path, accounts):
    with _console(tmp_path, accounts) as c:
        unknown = c.post("/api/auth/login", json={"username": "nobody", "password": "whatever it is"})
        wrong = c.post("/api/auth/login", json={"username": "ana", "password": "not the passphrase"})
        assert unknown.status_code == wrong.status_code == 401
        assert unknown.json() == wrong.json() == {"detail": "wrong username or password"}
        for _ in range(MAX_FAILURES - 2):  # the address has two failures already
            assert c.post("/api/auth/login", json={"username": "ana", "password": "guess"}).status_code == 401
        r = c.post("/api/auth/login", json={"username": "ana", "password": ADMIN[1]})  # even the right one now
        assert r.status_code == 429 and int(r.headers["Retry-After"]) > 0 and "try again in" in r.json()["detail"]
        assert "set-cookie" not in r.headers
    # another address, another user: the limit is per address and per username
    with TestClient(create_app(tmp_path / "r2", database=accounts), client=("127.0.0.2", 1)) as c:
        for _ in range(MAX_FAILURES):
            c.post("/api/auth/login", json={"username": "ana", "password": "guess"})
        assert c.post("/api/auth/login", json={"username": "ana", "password": ADMIN[1]}).status_code == 429
        assert c.post("/api/auth/login", json={"username": "ben", "password": THERAPIST[1]}).status_code == 429
    with TestClient(create_app(tmp_path / "r3", database=accounts), client=("127.0.0.3", 1)) as c:
        assert c.post("/api/auth/login", json={"username": "ben", "password": THERAPIST[1]}).status_code == 200


def test_a_change_without_the_csrf_token_is_refused_and_changes_nothing(tmp_path, accounts):
    with _console(tmp_path, accounts) as c:
        csrf = sign_in(c, THERAPIST)["csrf"]
        del c.headers[CSRF_HEADER]
        for headers in ({}, {CSRF_HEADER: "forged"}, {CSRF_HEADER: csrf[:-1]}):
            r = c.post("/api/patients", json={"identifier": "P-9"}, headers=headers)
            assert r.status_code == 403 and "CSRF" in r.json()["detail"], r.text
        assert c.get("/api/patients").json() == {"patients": []}  # a read needs no token; nothing was added
        assert c.post("/api/auth/logout").status_code == 403  # signing out is a change too
        r = c.post("/api/patients", json={"identifier": "P-9"}, headers={CSRF_HEADER: csrf})
        assert r.status_code == 201 and r.json()["identifier"] == "P-9"


def test_a_therapist_cannot_delete_another_account_nor_a_patient_an_administrator_can(tmp_path, accounts):
    with _console(tmp_path, accounts) as c:
        sign_in(c, THERAPIST)
        assert c.post("/api/patients", json={"identifier": "P-1"}).status_code == 201
        r = c.delete("/api/accounts/ana")
        assert r.status_code == 403 and "cannot close the account of 'ana'" in r.json()["detail"]
        assert c.delete("/api/accounts/ben").status_code == 403  # not even their own: an administrator closes
        assert c.post("/api/accounts", json={"username": "cai", "password": "a long passphrase"}).status_code == 403
        assert c.get("/api/accounts").status_code == 403
        assert c.delete("/api/patients/P-1").status_code == 403
    with _console(tmp_path, accounts) as admin:
        sign_in(admin, ADMIN)
        assert admin.delete("/api/accounts/ana").status_code == 403  # the last administrator stays
        assert admin.delete("/api/accounts/ben").json()["active"] is False
        assert admin.delete("/api/patients/P-1").status_code == 200
        assert [a["username"] for a in admin.get("/api/accounts").json()["accounts"]] == ["ana", "ben"]
    with _console(tmp_path, accounts) as c:  # a closed account cannot sign in, and its sessions ended
        r = c.post("/api/auth/login", json={"username": THERAPIST[0], "password": THERAPIST[1]})
        assert r.status_code == 401


def test_patients_limits_and_another_patients_session_number_is_404_not_data(tmp_path, accounts):
    from rehabkit.mechanisms.ankle import load_ankle
    from rehabkit.mechanisms.ankle.session import run_session
    from rehabkit.records.sessions import store_session
    from rehabkit.trajectories.therapy import Movement, TherapyProgramme

    with _console(tmp_path, accounts) as c:
        sign_in(c, THERAPIST)
        for ident in ("P-1", "P-2"):
            assert c.post("/api/patients", json={"identifier": ident, "affected_side": "left"}).status_code == 201
        r = c.put("/api/patients/P-1/limits/dorsiflexion", json={"hard": 15, "soft": 10})
        assert r.json()["limits"]["dorsiflexion"] == {"hard": 15.0, "soft": 10.0, "unit": "deg"}
        r = c.put("/api/patients/P-1/limits/speed", json={"hard": 40})
        assert r.json()["limits"]["speed"] == {"hard": 40.0, "soft": None, "unit": "mm/s"}
        r = c.put("/api/patients/P-1/limits/dorsiflexion", json={"hard": 120})
        assert r.status_code == 400 and "dorsiflexion" in r.json()["detail"]
        assert c.put("/api/patients/P-1/limits/elbow", json={"hard": 1}).status_code == 400
        assert c.get("/api/patients/P-3").status_code == 404
        prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.1, 0.1),), repetitions=1,
                                rate=20.0)  # fmt: skip
        session = run_session(load_ankle("prototype"), 1, prog.reference(), programme=prog)
        import datetime as dt

        with open_database(accounts) as db:
            n2 = store_session(db, "P-2", session, actor="ben", started_at=dt.datetime.now(dt.UTC)).number
        assert c.get(f"/api/patients/P-2/sessions/{n2}").json()["patient"] == "P-2"
        r = c.get(f"/api/patients/P-1/sessions/{n2}")
        assert r.status_code == 404 and "P-2" not in r.text
        assert c.get("/api/patients/P-1/sessions").json() == {"sessions": []}


def test_the_first_administrator_is_made_from_this_machine_only_and_only_once(tmp_path, db_url):
    body = {"username": "root", "password": "the first passphrase", "display_name": "Clinic admin"}
    with TestClient(create_app(tmp_path / "r", database=db_url), client=("10.1.2.3", 1)) as remote:
        assert remote.get("/api/auth/state").json()["setup_allowed"] is False
        assert remote.post("/api/auth/setup", json=body).status_code == 403
    with _console(tmp_path, db_url) as c:
        assert c.get("/api/auth/state").json() == {"signed_in": None, "csrf": None, "accounts_exist": False,
                                                   "setup_allowed": True}  # fmt: skip
        r = c.post("/api/auth/setup", json=body)
        assert r.status_code == 200 and r.json()["signed_in"]["role"] == "administrator"
        assert c.get("/api/patients").status_code == 200
        assert c.post("/api/auth/setup", json={**body, "username": "second"}).status_code == 409
        short = c.post("/api/accounts", json={"username": "cai", "password": "short"},
                       headers={CSRF_HEADER: r.json()["csrf"]})  # fmt: skip
        assert short.status_code == 400 and "at least 10" in short.json()["detail"]


def test_a_console_that_requires_login_answers_only_health_and_signing_in_anonymously(tmp_path, accounts):
    with _console(tmp_path, accounts, require_login=True) as c:
        assert c.get("/api/health").status_code == 200
        assert c.get("/").status_code == 200  # the pages hold no data
        for path in ("/api/limits", "/api/jobs", "/api/live/status"):
            assert c.get(path).status_code == 401, path
        assert c.post("/api/ankle/validate", json={}).status_code == 401
        sign_in(c, THERAPIST)
        assert c.get("/api/limits").status_code == 200
    with _console(tmp_path, accounts) as c:  # on this machine, design work needs no account
        assert c.get("/api/limits").status_code == 200


def test_a_jobs_that_names_a_patient_is_hidden_from_anonymous_requests(tmp_path, accounts):
    from tests.app.support import wait

    with _console(tmp_path, accounts) as c:
        sign_in(c, THERAPIST)
        c.post("/api/patients", json={"identifier": "P-1"})
        job = c.post("/api/patients/P-1/report").json()
        assert wait(c, job)["status"] == "done"
        with TestClient(c.app, client=LOCAL) as anonymous:
            assert anonymous.get(f"/api/jobs/{job['id']}").status_code == 401
            assert anonymous.get(f"/api/jobs/{job['id']}/files/progress.html").status_code == 401
            assert job["id"] not in {j["id"] for j in anonymous.get("/api/jobs").json()["jobs"]}
        page = c.get(f"/api/jobs/{job['id']}/files/progress.html")
        assert page.status_code == 200 and "P-1" in page.text
        assert job["id"] in {j["id"] for j in c.get("/api/jobs").json()["jobs"]}


def test_changing_ones_password_needs_the_current_one_ends_the_sessions_and_is_rate_limited(tmp_path, accounts):
    with _console(tmp_path, accounts) as c:
        sign_in(c, THERAPIST)
        r = c.post("/api/auth/password", json={"current": "not it", "new": "ben's newer passphrase"})
        assert r.status_code == 403 and r.json()["detail"] == "the current password does not match"
        r = c.post("/api/auth/password", json={"current": THERAPIST[1], "new": "ben's newer passphrase"})
        assert r.status_code == 200
        assert c.get("/api/patients").status_code == 401  # every session of the account ended, this one too
        sign_in(c, ("ben", "ben's newer passphrase"))
        for _ in range(MAX_FAILURES):
            c.post("/api/auth/password", json={"current": "guess", "new": "whatever it is"})
        r = c.post("/api/auth/password", json={"current": "ben's newer passphrase", "new": "another passphrase"})
        assert r.status_code == 429 and int(r.headers["Retry-After"]) > 0
