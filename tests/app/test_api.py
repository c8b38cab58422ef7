"""The console's JSON API (FastAPI TestClient): validation, jobs, limits, files."""

import json
import threading

import pytest

from rehabkit.mechanisms.ankle.session import outcome_line

pytest.importorskip("fastapi")
pytest.importorskip("httpx")

from fastapi.testclient import TestClient  # noqa: E402

from rehabkit.app.server import create_app  # noqa: E402
from tests.app.support import wait  # noqa: E402


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with TestClient(create_app(tmp_path_factory.mktemp("console"), workers=2, max_active=3)) as c:
        yield c


def test_pages_and_assets_are_served_offline(client):
    for page in ("/", "/therapy", "/design", "/biped", "/shoulder"):
        r = client.get(page)
        assert r.status_code == 200 and "<html" in r.text
        assert "http://" not in r.text and "https://" not in r.text  # no CDN, nothing fetched from outside
    js = client.get("/static/plotly.min.js")
    assert js.status_code == 200 and len(js.content) > 1_000_000
    assert client.get("/static/app.js").status_code == 200


def test_the_api_page_is_served_offline(client):
    """/api/docs is Swagger UI from this server: its HTML names no other host, and every file it names is served."""
    import re

    page = client.get("/api/docs")
    assert page.status_code == 200 and "SwaggerUIBundle" in page.text
    assert not re.search(r"https?://", page.text)  # no CDN, no favicon from elsewhere
    assert '"validatorUrl": null' in page.text  # no badge from the online validator
    assets = re.findall(r'(?:src|href)="([^"]+)"', page.text)
    assert len(assets) == 3 and all(a.startswith("/") and not a.startswith("//") for a in assets)
    for asset in assets:
        r = client.get(asset)
        assert r.status_code == 200 and len(r.content) > 500, asset
    assert client.get("/static/swagger-ui/swagger-ui-bundle.js").headers["content-type"].startswith("text/javascript")
    assert client.get("/static/swagger-ui/nope.js").status_code == 404
    assert client.get("/openapi.json").json()["info"]["title"] == "rehabkit console"
    assert client.get("/docs").status_code == 404  # FastAPI's own page (from a CDN) is off


def test_validation_messages_are_the_command_lines(client, capsys):
    """The same programme refused by the console and by ``rehabkit ankle therapy``, with the same message."""
    from rehabkit.cli.main import main

    for body, args in (({"positive_deg": 60}, ["--positive-deg", "60"]),
                       ({"rate_rep_per_min": 30}, ["--rate", "30"]),
                       ({"mode": 2, "movement": "abduction-adduction"}, ["--mode", "2", "--movement",
                                                                         "abduction-adduction"])):  # fmt: skip
        api = client.post("/api/ankle/validate", json=body).json()
        assert main(["ankle", "therapy", *args, "--json"]) == 2
        err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("compiling kernels")]
        cli = "\n".join(err).strip().removeprefix("error: ")  # (the first-compile notice is not the error)
        assert not api["ok"] and api["error"] == cli


def test_validation_is_the_command_lines(client):
    ok = client.post("/api/ankle/validate", json={"positive_deg": 30, "negative_deg": 20}).json()
    assert ok["ok"] and ok["sizing"]["ok"] and "[[movement]]" in ok["programme_toml"]
    bad = client.post("/api/ankle/validate", json={"positive_deg": 60}).json()
    assert not bad["ok"] and "range of motion" in bad["error"] and "45.8" in bad["error"]
    fast = client.post("/api/ankle/validate", json={"rate_rep_per_min": 30}).json()
    assert not fast["ok"] and "beyond the motor" in fast["error"]
    locked = client.post("/api/ankle/validate", json={"mode": 2, "movement": "abduction-adduction"}).json()
    assert not locked["ok"] and "mode 2" in locked["error"]


def test_bad_and_oversized_requests_get_clear_4xx(client):
    r = client.post("/api/ankle/therapy", json={"positive_deg": 600})
    assert r.status_code == 422 and "positive_deg" in r.json()["detail"] and "600" in r.json()["detail"]
    r = client.post("/api/ankle/therapy", json={"unknown_field": 1})
    assert r.status_code == 422 and "unknown_field" in r.json()["detail"]
    r = client.post("/api/ankle/therapy", json={"repetitions": 100})
    assert r.status_code == 413 and "600 s" in r.json()["detail"]
    r = client.post("/api/ankle/therapy", json={"positive_deg": 60})
    assert r.status_code == 400 and "range of motion" in r.json()["detail"]
    r = client.post("/api/biped/simulate", json={"cycles": 20})
    assert r.status_code == 413
    r = client.post("/api/biped/simulate", json={"height_m": 1.2, "mass_kg": 60})
    assert r.status_code == 400 and "height" in r.json()["detail"]
    r = client.post("/api/biped/simulate", json={"kp": [1, 2]})
    assert r.status_code == 422 and "six values" in r.json()["detail"]
    g = client.get("/api/ankle/geometry/prototype").json()
    r = client.post("/api/ankle/singularity", json={"geometry": g, "grid": 900})
    assert r.status_code == 413
    assert client.get("/api/jobs/nope").status_code == 404


def test_therapy_job_results_and_downloads(client):
    job = client.post("/api/ankle/therapy", json={"repetitions": 1}).json()
    assert job["status"] in ("queued", "running", "done")
    done = wait(client, job)
    assert done["status"] == "done" and done["progress"] == 1.0
    m = done["result"]["metrics"]
    assert m["max_actuator_error_mm"] < 1.0 and not m["stopped"]
    assert done["result"]["outcome"] == {"stopped": False, "text": outcome_line(m), "reason": None,
                                         "explanation": None, "category": None, "time_s": None}  # fmt: skip
    assert done["message"] == "done"
    series, frames = done["result"]["series"], done["result"]["frames"]
    assert len(series["time_s"]) <= 1500 and len(series["q_ref_mm"][0]) == 2
    assert len(frames["time_s"]) <= 150 and len(frames["B_m"][0]) == 2
    csv = client.get(done["files"]["timeseries.csv"])
    assert csv.status_code == 200 and csv.text.startswith("time_s,")
    toml = client.get(done["files"]["programme.toml"]).text
    assert "repetitions = 1" in toml
    # nothing outside the job's own files
    for name in ("..%2F..%2Fetc%2Fpasswd", "%2e%2e%2F%2e%2e%2Fetc%2Fpasswd", "secret.txt", "%2e%2e", "..%5Cx"):
        assert client.get(f"/api/jobs/{job['id']}/files/{name}").status_code == 404


def test_a_simulated_patient_from_the_console(client):
    """The therapy page's simulated patient: the session runs with its torque, and the results give the true torque,
    the robot's estimate of it and how well the one followed the other."""
    body = {"repetitions": 1, "positive_deg": 20, "negative_deg": 12, "rate_rep_per_min": 3,
            "simulated_patient": "spastic"}  # fmt: skip
    done = wait(client, client.post("/api/ankle/therapy", json=body).json())
    m = done["result"]["metrics"]
    assert m["simulated_patient"] == "spastic" and not m["stopped"]
    assert m["patient_torque_psi_x_estimate_rms_error_Nm"] < 0.15 * m["patient_torque_psi_x_peak_Nm"]
    series = done["result"]["series"]
    assert len(series["patient_torque_Nm"]) == len(series["time_s"]) == len(series["patient_torque_estimated_Nm"])
    plain = wait(client, client.post("/api/ankle/therapy", json={"repetitions": 1}).json())
    assert "patient_torque_Nm" not in plain["result"]["series"]
    assert "simulated_patient" not in plain["result"]["metrics"]
    refused = client.post("/api/ankle/therapy", json={"repetitions": 1, "simulated_patient": "nobody"})
    assert refused.status_code == 422


def test_a_resistive_session_from_the_console(client):
    """The therapy page's therapy mode: a resistive spring set for the patient, the commanded pose in the results."""
    body = {"repetitions": 1, "positive_deg": 10, "negative_deg": 10, "rate_rep_per_min": 4,
            "simulated_patient": "stiff", "therapy_mode": "resistive", "stiffness_nm_per_rad": 60}  # fmt: skip
    done = wait(client, client.post("/api/ankle/therapy", json=body).json())
    m = done["result"]["metrics"]
    assert m["therapy_mode"] == "resistive" and not m["stopped"]
    assert m["psi_x_deviation_max_deg"] > 0.5  # the stiff ankle's own spring deflected the robot's
    series = done["result"]["series"]
    assert len(series["psi_commanded_deg"]) == len(series["time_s"])
    toml = client.get(done["files"]["programme.toml"]).text
    assert 'therapy = "resistive"' in toml and "stiffness_nm_per_rad = 60.0" in toml
    refused = client.post("/api/ankle/therapy", json={"repetitions": 1, "therapy_mode": "free"})
    assert refused.status_code == 422


def test_fault_injection_from_the_console(client):
    job = client.post("/api/ankle/therapy", json={"repetitions": 1, "inject_fault": "encoder-dropout@2"}).json()
    done = wait(client, job)
    assert done["result"]["metrics"]["stop_reason"] == "sensor-missing"
    outcome = done["result"]["outcome"]  # the page's headline says it stopped, when, why and how
    assert outcome["stopped"] is True and outcome["text"].startswith("STOPPED at 2.005 s (category 1)")
    assert "encoder stopped answering" in outcome["text"]
    # the parts of the page's warning banner, and the job's last message: it ran to its end, the session did not
    assert (outcome["reason"], outcome["category"], outcome["time_s"]) == ("sensor-missing", "category 1", 2.005)
    assert outcome["explanation"] == "an encoder stopped answering"
    assert done["status"] == "done" and done["message"] == "stopped: sensor-missing, category 1, at t = 2.005 s"
    assert None in [row[0] for row in done["result"]["series"]["q_encoder_mm"]]  # the dropped readings


def test_concurrent_jobs_do_not_mix(client):
    """Three jobs at once (two workers): each gets its own programme's result."""
    amplitudes = (10.0, 20.0, 30.0)
    jobs = [client.post("/api/ankle/therapy", json={"repetitions": 1, "positive_deg": a, "negative_deg": 5}).json()
            for a in amplitudes]  # fmt: skip
    results = [wait(client, j) for j in jobs]
    for a, r in zip(amplitudes, results):
        peak = max(row[0] for row in r["result"]["series"]["psi_ref_deg"])
        assert peak == pytest.approx(a, abs=1e-3)
        assert max(row[0] for row in r["result"]["series"]["psi_deg"]) == pytest.approx(a, abs=0.05)
    assert len({r["id"] for r in results}) == 3


def test_a_full_queue_is_refused(client):
    """max_active = 3: with three jobs queued or running, a fourth request gets 429 and a clear message."""
    jobs = client.app.state.jobs
    release = threading.Event()
    held = [jobs.submit("hold", {}, lambda job: release.wait(30) and {}) for _ in range(3)]
    try:
        r = client.post("/api/ankle/therapy", json={"repetitions": 1})
        assert r.status_code == 429 and "limit is 3" in r.json()["detail"]
    finally:
        release.set()
    for job in held:
        wait(client, {"id": job.id})
    assert client.post("/api/ankle/therapy", json={"repetitions": 1}).status_code == 202


def test_design_endpoints(client):
    g = client.get("/api/ankle/geometry/table-4.1").json()
    fk = client.post("/api/ankle/fk", json={"geometry": g, "mode": 1, "q1_mm": -67.0407, "q2_mm": -67.0407}).json()
    assert fk["solutions"] == 8 and sum(a["working"] for a in fk["assembly_modes"]) == 1
    working = next(a for a in fk["assembly_modes"] if a["working"])
    assert working["B1_mm"] == pytest.approx([-50, 0, 86.6025], abs=2e-3)  # thesis Table 4.3
    smap = client.post("/api/ankle/singularity", json={"geometry": g, "mode": 2, "grid": 21}).json()
    assert smap["summary"]["type2_points"] > 0  # mode 2 is singular along psi_z = 0 (D10)
    g["d1_mm"] = 1.0
    r = client.post("/api/ankle/fk", json={"geometry": g, "mode": 1, "q1_mm": 0, "q2_mm": 0})
    assert r.status_code == 422 and "d1" in r.json()["detail"]  # AnkleGeometry refuses it: at the request


def test_biped_job(client):
    done = wait(client, client.post("/api/biped/simulate", json={"experiment": "gait", "cycles": 0.25}).json())
    assert done["status"] == "done"
    r = done["result"]
    assert r["metrics"]["max_abs_error_deg"]["right_hip"] < 4.0
    assert len(r["frames"]["legs_m"][0]) == 2 and len(r["frames"]["legs_m"][0][0]) == 4
    person = wait(client, client.post("/api/biped/simulate", json={"cycles": 0.25, "height_m": 1.7,
                                                                   "mass_kg": 65}).json())  # fmt: skip
    assert "1.7 m" in person["result"]["model"]


def test_shoulder_synthesis_job(client):
    done = wait(client, client.post("/api/shoulder/synthesize", json={"kind": "kinematic", "seed": 1,
                                                                       "n_starts": 8}).json())  # fmt: skip
    assert done["status"] == "done"
    sols = done["result"]["solutions"]
    assert sols and all(s["objective"] < 1e-10 for s in sols)
    frames = sols[0]["scene"]["frames"]
    assert len(frames) == 7 and len(frames[0]["link_arcs"]) == 3
    assert client.post("/api/shoulder/synthesize", json={"n_starts": 10**6}).status_code == 422


def test_shoulder_geometries_and_analysis(client, capsys):
    g = client.get("/api/shoulder/geometry/thesis-static-3").json()
    assert g["name"] == "thesis-static-3" and len(g["ratios"]) == 4 and "[gears]" in g["toml"]
    assert g["arcs_deg"] == pytest.approx([95.128947, 54.674527, 52.676762], abs=1e-5)
    assert client.get("/api/shoulder/geometry/thesis-kinematic-1").json()["ratios"] is None
    r = client.get("/api/shoulder/geometry/nope")
    assert r.status_code == 404 and "'nope'" in r.json()["detail"] and "thesis-static-1" in r.json()["detail"]
    # the same analysis as the command line
    from rehabkit.cli.main import main

    body = {"solution": "thesis-static-1", "phi_deg": 20, "eta_deg": 10}
    api = client.post("/api/shoulder/analyze", json=body).json()
    assert main(["shoulder", "analyze", "--phi", "20", "--eta", "10", "--solution", "thesis-static-1", "--json"]) == 0
    assert api == json.loads(capsys.readouterr().out)  # the same code: the same numbers
    # built-in names only: the console opens no file a client names
    r = client.post("/api/shoulder/analyze", json={"solution": "/etc/passwd"})
    assert r.status_code == 400 and "'/etc/passwd'" in r.json()["detail"] and "TOML" not in r.json()["detail"]
    r = client.post("/api/shoulder/analyze", json={"phi_deg": 1000})
    assert r.status_code == 422 and "phi_deg" in r.json()["detail"]


def test_an_idempotency_key_starts_one_job(client):
    """The same Idempotency-Key again answers with the job it started; the list of jobs holds one."""
    before = {j["id"] for j in client.get("/api/jobs").json()["jobs"]}
    body, key = {"repetitions": 1, "positive_deg": 12}, {"Idempotency-Key": "one-press-of-run"}
    first = client.post("/api/ankle/therapy", json=body, headers=key)
    again = client.post("/api/ankle/therapy", json=body, headers=key)
    assert first.status_code == again.status_code == 202 and first.json()["id"] == again.json()["id"]
    listed = [j for j in client.get("/api/jobs").json()["jobs"] if j["id"] not in before]
    assert [j["id"] for j in listed] == [first.json()["id"]] and listed[0]["kind"] == "ankle-therapy"
    assert "result" not in listed[0]  # the list is light: the results are at /api/jobs/{id}
    # the key with other parameters (or on another endpoint) is refused; a key spelled wrong too
    r = client.post("/api/ankle/therapy", json={**body, "positive_deg": 13}, headers=key)
    assert r.status_code == 422 and "one-press-of-run" in r.json()["detail"]
    r = client.post("/api/biped/simulate", json={"cycles": 0.25}, headers=key)
    assert r.status_code == 422 and "ankle-therapy" in r.json()["detail"]
    r = client.post("/api/ankle/therapy", json=body, headers={"Idempotency-Key": "two words"})
    assert r.status_code == 422 and "Idempotency-Key" in r.json()["detail"]
    # a refused submission does not keep its key: the corrected one, with the same key, starts its job
    retry = {"Idempotency-Key": "corrected"}
    assert client.post("/api/ankle/therapy", json={"positive_deg": 60}, headers=retry).status_code == 400
    fixed = client.post("/api/ankle/therapy", json=body, headers=retry)
    assert fixed.status_code == 202 and fixed.json()["id"] != first.json()["id"]
    for job in (first.json(), fixed.json()):
        wait(client, job)
    # without a key, each submission is a job of its own (two identical programmes may be meant)
    a, b = (client.post("/api/ankle/therapy", json=body).json() for _ in range(2))
    assert a["id"] != b["id"]
    for job in (a, b):
        wait(client, job)
    assert len([j for j in client.get("/api/jobs").json()["jobs"] if j["id"] not in before]) == 4


def test_a_key_being_prepared_is_not_claimed_twice(tmp_path):
    """While one request holds a key (preparing its job), the same key is refused (409), and free again after."""
    from rehabkit.app.jobs import DuplicateSubmissionError, JobManager

    jobs = JobManager(tmp_path)
    try:
        with jobs.claim("k", "x", {}) as earlier:
            assert earlier is None
            with pytest.raises(DuplicateSubmissionError), jobs.claim("k", "x", {}):
                pass
        with jobs.claim("k", "x", {}) as earlier:  # released: nothing was submitted under it
            assert earlier is None
            job = jobs.submit("x", {}, lambda j: {}, key="k")
        with jobs.claim("k", "x", {}) as earlier:
            assert earlier is job
    finally:
        jobs.shutdown()


def test_the_assessment_page_and_its_job(client):
    """The Assessment page is served; its job assesses a simulated patient and serves the report, the plots and the
    results beside the patient's true values; a speed beyond the drive's ramps is refused with the field named."""
    assert client.get("/assessment").status_code == 200
    body = {"simulated_patient": "stiff", "spasticity": False}
    done = wait(client, client.post("/api/ankle/assess", json=body).json())
    assert done["status"] == "done", done
    r = done["result"]
    assert [d["direction"] for d in r["directions"]] == ["plantarflexion", "dorsiflexion", "adduction", "abduction"]
    first = r["directions"][0]
    assert abs(first["rom_deg"] - r["truth"]["directions"]["plantarflexion"]["rom_deg"]) <= 1.0
    for name in ("report.html", "assessment.json", "range_of_motion.png"):
        assert client.get(done["files"][name]).status_code == 200
    refused = client.post("/api/ankle/assess", json={"speeds_deg_s": [90.0]})
    assert refused.status_code == 422 and "90 deg/s" in refused.text
