"""Regression tests of issue 12 for the console: what the command line refuses is refused at the request, no 5xx
from input, short error bodies, the body limit, the admission limit (a real uvicorn server), and job folders
pruned by age and size across restarts."""

import concurrent.futures
import json
import os
import socket
import threading
import time

import pytest

pytest.importorskip("fastapi")
uvicorn = pytest.importorskip("uvicorn")
httpx = pytest.importorskip("httpx")

from fastapi.testclient import TestClient  # noqa: E402

from rehabkit.app.jobs import MARKER  # noqa: E402
from rehabkit.app.server import create_app  # noqa: E402
from tests.app.support import PROTOTYPE, wait  # noqa: E402


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with TestClient(create_app(tmp_path_factory.mktemp("hardening")), raise_server_exceptions=False) as c:
        yield c


def strict_json(text):
    def refuse(name):
        raise AssertionError(f"{name} in a JSON answer")

    return json.loads(text, parse_constant=refuse)


# --- the 11 requests the CLI refuses and the console accepted with 202 -----------------------------------------

REFUSED = [
    ("/api/biped/simulate", {"kp": [-1e9] * 6}, "kp"),
    ("/api/biped/simulate", {"kv": [-1e308] * 6}, "kv"),
    ("/api/biped/simulate", {"experiment": "position", "set_points_deg": [1e308] * 6}, "set_points_deg"),
    ("/api/biped/simulate", {"experiment": "position", "set_points_deg": [90, 0, 20, -15, -90, 1e308]},
     "set_points_deg.5"),
    ("/api/biped/simulate", {"cycles": 1e-9}, "cycles"),
    ("/api/ankle/therapy", {"inject_fault": "foo@1"}, "inject_fault"),
    ("/api/ankle/therapy", {"inject_fault": "@1.2.3"}, "inject_fault"),
    ("/api/ankle/therapy", {"inject_fault": "@."}, "inject_fault"),
    ("/api/ankle/therapy", {"inject_fault": "encoder-dropout@1.2.3"}, "inject_fault"),
    ("/api/ankle/therapy", {"inject_fault": "encoder-dropout@."}, "inject_fault"),
    ("/api/ankle/therapy", {"repetitions": True}, "repetitions"),
    ("/api/ankle/validate", {"repetitions": True}, "repetitions"),
    ("/api/ankle/therapy", {"mode": True}, "mode"),
    ("/api/ankle/therapy", {"positive_deg": True}, "positive_deg"),
    ("/api/ankle/therapy", {"inject_fault": "encoder-dropout@nan"}, "inject_fault"),
    ("/api/ankle/therapy", {"inject_fault": "encoder-dropout@-1"}, "inject_fault"),
    ("/api/shoulder/synthesize", {"n_starts": True}, "n_starts"),
    ("/api/ankle/singularity", {"geometry": PROTOTYPE, "grid": 11.0}, "grid"),
    ("/api/ankle/fk", {"geometry": {**PROTOTYPE, "d1_mm": 1.0}, "q1_mm": 0, "q2_mm": 0}, "d1"),
]  # fmt: skip


@pytest.mark.parametrize("url, body, field", REFUSED, ids=[f"{u.split('/')[-1]}-{b}"[:60] for u, b, _ in REFUSED])
def test_what_the_cli_refuses_is_refused_at_the_request(client, url, body, field):
    r = client.post(url, json=body)
    assert r.status_code == 422, r.text
    assert field in r.json()["detail"]
    assert not client.app.state.jobs._jobs or all(j.kind == "hold" for j in client.app.state.jobs._jobs.values())


def test_a_fault_after_the_sessions_end_is_refused(client):
    # beyond any session (the library's fault-time bound): refused at the request, naming the bound
    r = client.post("/api/ankle/validate", json={"repetitions": 1, "inject_fault": "encoder-dropout@1e9"})
    assert r.status_code == 422 and "inject_fault" in r.text and "7200 s" in r.text, r.text
    # within the bound but after this session's end (13.5 s): the session's length is named
    body = {"repetitions": 1, "inject_fault": "encoder-dropout@100"}
    v = client.post("/api/ankle/validate", json=body).json()
    assert not v["ok"] and "after the session's end" in v["error"] and "13.5" in v["error"]
    r = client.post("/api/ankle/therapy", json=body)
    assert r.status_code == 400 and "after the session's end" in r.json()["detail"]
    assert client.post("/api/ankle/validate", json={"repetitions": 1, "inject_fault": "encoder-dropout@2"}).json()["ok"]


def test_the_request_models_delegate_to_the_library():
    """A geometry within every Field limit that the library refuses: the 422 carries the library's own message."""
    from pydantic import ValidationError

    from rehabkit.app.services import GeometryRequest
    from rehabkit.errors import InvalidParameterError
    from rehabkit.mechanisms.ankle.geometry import AnkleGeometry

    lengths = {**PROTOTYPE, "d1_mm": 50.0}  # in bounds, but the rod cannot reach its platform point
    with pytest.raises(InvalidParameterError) as library:
        AnkleGeometry(**{k.removesuffix("_mm"): v * 1e-3 for k, v in lengths.items()})
    with pytest.raises(ValidationError) as console:
        GeometryRequest(**lengths)
    assert str(library.value) in str(console.value)


# --- no 5xx from input -------------------------------------------------------------------------------------------

ISSUE_GEOMETRIES = [
    ("/api/ankle/singularity", {"geometry": {"b_mm": 115.37, "c_mm": 100.45, "d1_mm": 206, "d2_mm": 206,
                                             "e12_mm": 118.18, "e13_mm": 2000, "e23_mm": 2000}, "mode": 2, "grid": 11}),
    ("/api/ankle/singularity", {"geometry": {"b_mm": 115.37, "c_mm": 100.45, "d1_mm": 206, "d2_mm": 206,
                                             "e12_mm": 1e-300, "e13_mm": 2000, "e23_mm": 2000}, "mode": 2, "grid": 11}),
    ("/api/ankle/fk", {"geometry": {**PROTOTYPE, "d2_mm": 2000, "e12_mm": 1e-300, "e13_mm": 2000, "e23_mm": 172.98},
                       "mode": 2, "q1_mm": -941.6, "q2_mm": 284.8}),
    ("/api/ankle/fk", {"geometry": {**PROTOTYPE, "d1_mm": 2000, "d2_mm": 2000}, "mode": 1, "q1_mm": 0, "q2_mm": 0}),
]  # fmt: skip


@pytest.mark.parametrize("url, body", ISSUE_GEOMETRIES)
def test_the_issues_500s_are_answered_without_5xx_or_nan(client, url, body):
    r = client.post(url, json=body)
    assert r.status_code < 500, r.text
    strict_json(r.text)


def test_a_map_that_assembles_at_few_angles_is_finite_json(client):
    """The issue's geometry assembles at 11 of 121 angles: the summary counts them and holds no NaN (a 500 before)."""
    r = client.post("/api/ankle/singularity", json=ISSUE_GEOMETRIES[0][1])
    assert r.status_code == 200
    summary = strict_json(r.text)["summary"]
    assert summary["reachable_points"] == 11 and summary["type2_points"] == 11


def test_nan_in_a_result_is_null_in_the_json():
    """The console's one JSON encoder: a non-finite number a library gap might leave becomes null, never NaN."""
    from rehabkit.app.jsonout import dumps

    text = dumps({"a": [1.0, float("nan")], "b": {"c": float("inf")}, "d": "nan"}).decode()
    assert strict_json(text) == {"a": [1.0, None], "b": {"c": None}, "d": "nan"}


def test_one_error_design(tmp_path):
    """A numerical failure on accepted input is a 400 with a short message; any other exception a bare 500."""
    app = create_app(tmp_path)

    @app.get("/boom/overflow")
    def overflow():
        raise OverflowError("(34, 'Numerical result out of range')")

    @app.get("/boom/bug")
    def bug():
        raise KeyError("secret internals")

    with TestClient(app, raise_server_exceptions=False) as c:
        r = c.get("/boom/overflow")
        assert r.status_code == 400 and "OverflowError" in r.json()["detail"]
        r = c.get("/boom/bug")
        assert r.status_code == 500 and r.json() == {"detail": "internal error (see the server log)"}


# --- short error bodies, the body limit -----------------------------------------------------------------------


def test_a_10_mb_body_is_refused_at_once_and_not_echoed(client):
    big = json.dumps({"inject_fault": "x" * 10_000_000})
    r = client.post("/api/ankle/validate", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and len(r.content) < 300 and "limit" in r.json()["detail"]


def test_a_streamed_body_without_length_is_cut_at_the_limit(client):
    def chunks():
        yield b'{"inject_fault": "'
        for _ in range(40):
            yield b"x" * 65536
        yield b'"}'

    r = client.post("/api/ankle/validate", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and len(r.content) < 300


def test_an_echoed_input_is_short(client):
    r = client.post("/api/ankle/validate", json={"inject_fault": "y" * 500_000})
    assert r.status_code == 422 and "inject_fault" in r.json()["detail"] and len(r.content) < 400
    r = client.post("/api/ankle/validate", json={"movement": "z" * 500_000})
    assert r.status_code == 422 and len(r.content) < 600
    r = client.post("/api/biped/simulate", json={"kp": [-1.0] * 100_000})
    assert r.status_code == 422 and len(r.content) < 2000
    r = client.get("/api/jobs/" + "a" * 5000)
    assert r.status_code == 404 and len(r.content) < 300


# --- the admission limit, on a real server --------------------------------------------------------------------


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    app = create_app(tmp_path_factory.mktemp("admission"), workers=1, max_computing=2)
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    t0 = time.time()
    while not srv.started:
        assert time.time() - t0 < 30, "the console did not start"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}", app
    srv.should_exit = True
    thread.join(timeout=10)


def test_concurrent_expensive_requests_beyond_the_limit_get_429(server):
    url, app = server
    body = {"geometry": PROTOTYPE, "mode": 1, "grid": 201}
    httpx.post(url + "/api/ankle/singularity", json={**body, "grid": 11}, timeout=300)  # warm
    barrier = threading.Barrier(8)

    def one(_):
        barrier.wait()
        return httpx.post(url + "/api/ankle/singularity", json=body, timeout=300)

    with concurrent.futures.ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(one, range(8)))
    statuses = sorted(a.status_code for a in answers)
    assert set(statuses) <= {200, 429}, statuses
    assert 1 <= statuses.count(200) <= 8 - statuses.count(429) and statuses.count(429) >= 1, statuses
    busy = next(a for a in answers if a.status_code == 429)
    assert busy.headers["Retry-After"] == "1" and "limit is 2" in busy.json()["detail"]
    assert app.state.admission.active == 0
    # validate, fk and job submission are behind the same limit
    assert httpx.post(url + "/api/ankle/validate", json={"repetitions": 1}, timeout=300).status_code == 200


# --- job folders pruned by age and size, across restarts ------------------------------------------------------


def _job_folder(root, name, size=0, age_days=0.0, marker=True):
    folder = root / name
    folder.mkdir()
    if marker:
        (folder / MARKER).write_text("rehabkit console job\n")
    if size:
        (folder / "timeseries.csv").write_bytes(b"0" * size)
    when = time.time() - age_days * 86400.0
    os.utime(folder, (when, when))
    return folder


def test_job_folders_are_pruned_by_age_and_size_across_restarts(tmp_path):
    root = tmp_path / "results"
    root.mkdir()
    old = _job_folder(root, "0123456789abcdef", 1000, age_days=8)
    not_a_job = _job_folder(root, "fedcba9876543210", 1000, age_days=30, marker=False)  # the name only: kept
    users = root / "my-thesis"  # a user's folder in the results folder: never touched
    users.mkdir()
    (users / "notes.txt").write_text("keep me")
    os.utime(users, (time.time() - 90 * 86400,) * 2)
    link = root / "00000000deadbeef"  # a link named like a job: never followed, never removed
    link.symlink_to(users, target_is_directory=True)
    sizes = [_job_folder(root, f"{i:016x}"[::-1].replace("0", "a"), 400_000, age_days=3 - i * 0.5)
             for i in range(5)]  # fmt: skip  # 5 x 0.4 MB, the first the oldest

    app = create_app(root, max_results_mb=1.0)  # a restart: the start-up scan prunes
    assert not old.exists()
    assert not_a_job.exists() and users.exists() and (users / "notes.txt").exists() and link.is_symlink()
    kept = [f for f in sizes if f.exists()]
    assert kept == sizes[-2:]  # the oldest removed until at most 1 MiB is left
    assert app.state.jobs.results_bytes() <= 2**20

    # a job of this process is never removed while it runs, even beyond the bound
    release = threading.Event()
    held = app.state.jobs.submit("hold", {}, lambda job: release.wait(30) and {})
    app.state.jobs.max_bytes = 0
    app.state.jobs.prune_folders()
    assert held.folder.exists() and not any(f.exists() for f in sizes)
    release.set()
    t0 = time.time()
    while held.folder.exists():  # after the job, its own end prunes it (max_bytes 0)
        assert time.time() - t0 < 10
        time.sleep(0.05)
    app.state.jobs.shutdown()

    # a second restart with the defaults keeps a fresh job's folder, and the bound holds across the restarts
    app2 = create_app(root, max_results_mb=1.0)
    with TestClient(app2) as c:
        job = c.post("/api/biped/simulate", json={"experiment": "position", "duration_s": 0.05}).json()
        assert wait(c, job)["status"] == "done"
        assert (root / job["id"] / MARKER).is_file()
    assert (root / job["id"]).exists() and app2.state.jobs.results_bytes() <= 2**20
    assert not_a_job.exists() and users.exists()


def test_pruning_is_configured_by_the_environment(tmp_path, monkeypatch):
    root = tmp_path / "r"
    root.mkdir()
    f = _job_folder(root, "aaaaaaaaaaaaaaaa", 10, age_days=2)
    monkeypatch.setenv("REHABKIT_KEEP_DAYS", "1")
    create_app(root).state.jobs.shutdown()
    assert not f.exists()
    monkeypatch.setenv("REHABKIT_KEEP_DAYS", "soon")
    from rehabkit.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="REHABKIT_KEEP_DAYS"):
        create_app(root)


def test_the_end_of_a_burst_is_always_trimmed():
    """A release within the interval of the last trim is deferred, not dropped: one trim follows the interval."""
    from rehabkit.app import compute

    if compute._MALLOC_TRIM is None:
        pytest.skip("no glibc malloc_trim on this system")
    interval = 2.0
    earlier = compute._pending_trim
    if earlier is not None:  # a trim an earlier test's request deferred: it would fire in the middle of this one
        earlier.join(timeout=60)
    time.sleep(0.1)
    compute.release_memory(min_interval=0.0)  # a trim now: the interval starts when it ends
    before = compute._last_trim
    assert not compute.release_memory(min_interval=interval)  # too soon: deferred
    assert not compute.release_memory(min_interval=interval)  # still one pending trim, not two
    assert compute._last_trim == before and compute._pending_trim is not None
    deadline = time.monotonic() + interval + 15.0
    while compute._last_trim == before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert compute._last_trim > before and compute._pending_trim is None


def test_a_trim_now_cancels_the_trim_an_earlier_call_deferred():
    """Once a trim has run, the one an earlier call deferred would trim a second time within the interval."""
    from rehabkit.app import compute

    if compute._MALLOC_TRIM is None:
        pytest.skip("no glibc malloc_trim on this system")
    earlier = compute._pending_trim
    if earlier is not None:
        earlier.join(timeout=60)
    compute.release_memory(min_interval=0.0)
    assert not compute.release_memory(min_interval=0.5)  # deferred
    deferred = compute._pending_trim
    assert deferred is not None
    assert compute.release_memory(min_interval=0.0)  # a trim now
    after = compute._last_trim
    deferred.join(timeout=10)
    time.sleep(0.8)  # past the deferred trim's time
    assert deferred.finished.is_set() and compute._pending_trim is None and compute._last_trim == after
