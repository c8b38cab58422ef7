"""A patient's simulated ankle and assessments through the console: kept, assessed as a job, stored, and lined up
as progress."""

from __future__ import annotations

from fastapi.testclient import TestClient

from rehabkit.app.server import create_app
from tests.app.support import wait
from tests.app.test_accounts import LOCAL, THERAPIST, sign_in
from tests.app.test_patient_sessions import therapist  # noqa: F401  (the fixture)


def test_a_patients_ankle_is_kept_assessed_and_the_progress_listed(tmp_path, therapist):  # noqa: F811
    with TestClient(create_app(tmp_path / "res", database=therapist), client=LOCAL) as c:
        sign_in(c, THERAPIST)
        c.post("/api/patients", json={"identifier": "P-1"})
        assert c.get("/api/patients/P-1/model").json()["toml"] is None
        refused = c.post("/api/patients/P-1/assessments", json={"spasticity": False})
        assert refused.status_code == 400 and "no simulated ankle kept" in refused.json()["detail"]
        kept = c.put("/api/patients/P-1/model", json={"builtin": "stiff"})
        assert kept.status_code == 200 and 'name = "stiff"' in kept.json()["toml"]
        bad = c.put("/api/patients/P-1/model", json={"toml": "[passive.flexion-extension]\nstiffness_Nm_per_rad = -3"})
        assert bad.status_code in (400, 422) and "stiffness" in bad.text
        for _ in range(2):
            job = c.post("/api/patients/P-1/assessments", json={"spasticity": False})
            assert job.status_code == 202, job.text
            done = wait(c, job.json())
            assert done["status"] == "done", done
        assert done["result"]["stored_assessment"] == {"patient": "P-1", "number": 2}
        listed = c.get("/api/patients/P-1/assessments").json()
        assert [a["number"] for a in listed["assessments"]] == [1, 2]
        rom = listed["progress"]["plantarflexion range (deg)"]
        assert len(rom) == 2 and abs(rom[0] - 14.92) < 1.0  # the stiff ankle's plantarflexion range
        assert c.get("/api/patients/P-9/assessments").status_code == 404
