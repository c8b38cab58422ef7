"""Console routes of the assessment (``docs/assessment.md``): a simulated patient assessed on the ankle robot as a job,
its progress told ramp by ramp, its report and plots (the command line's, :mod:`rehabkit.reports.assessment`)
served from the job's folder.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from rehabkit.app.jobs import Job, JobManager
from rehabkit.app.server import IdempotencyKey

__all__ = ["AssessmentRequest", "register", "run_assessment"]


class AssessmentRequest(BaseModel):
    """``rehabkit ankle assess``'s options, at the console's limits."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    simulated_patient: Literal["normal", "stiff", "spastic"] = "normal"
    mode: Literal[1, 2] = 1
    threshold_Nm: float = Field(8.0, ge=1.0, le=50.0)
    speeds_deg_s: list[float] = Field(default_factory=lambda: [3.0, 6.0, 9.0, 12.0, 15.0], min_length=1,
                                      max_length=8)  # fmt: skip
    spasticity: bool = True
    plant: Literal["model", "mujoco"] = "model"

    @field_validator("speeds_deg_s")
    @classmethod
    def _speeds(cls, values):
        for v in values:
            if not (math.isfinite(v) and 0.5 <= v <= 30.0):
                raise ValueError(f"spasticity speed = {v:g} deg/s is beyond the drive's ramps (limit 0.5 to 30 deg/s)")
        return values

    def speeds(self) -> tuple[float, ...]:
        """The stretch speeds (rad/s)."""
        return tuple(math.radians(v) for v in self.speeds_deg_s)


def run_assessment(req: AssessmentRequest, job: Job, patient=None, on_result=None) -> dict:
    """The assessment job: the ramps, then ``assessment.json``, the plots and ``report.html`` in the job's folder.

    ``patient``: the simulated ankle assessed (a :class:`~rehabkit.patient.model.PatientModel`; by default the
    request's); ``on_result``: called with the assessment before the files are written (a patient's is stored
    there), its return value kept as the result's ``stored_assessment``."""
    from rehabkit.mechanisms.ankle import load_ankle
    from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient
    from rehabkit.multibody.plants import ankle_plant
    from rehabkit.patient import load_patient
    from rehabkit.reports.assessment import truth_of, write_assessment

    patient = load_patient(req.simulated_patient) if patient is None else patient
    opts = AssessmentOptions(threshold=req.threshold_Nm, speeds=req.speeds(), spasticity=req.spasticity)

    def progress(done, total) -> None:
        job.report(0.05 + 0.85 * done / max(total, 1), f"ramps run: {done} of {total}")

    job.report(0.02, "the slow ramps")
    result = assess_patient(load_ankle("prototype"), req.mode, patient, opts, plant=ankle_plant(req.plant),
                            progress=progress)  # fmt: skip
    stored = None
    if on_result is not None:
        job.report(0.9, "storing the assessment in the records")
        stored = on_result(result)
    job.report(0.92, "plots and report")
    files = write_assessment(job.folder, result, patient)
    out = {}
    for key, path in files.items():
        name = Path(path).name
        job.file(name)
        out[key] = name
    out = {**result.to_dict(), "truth": truth_of(result, patient), "files": out}
    if stored is not None:
        out["stored_assessment"] = stored
    return out


def register(app, jobs: JobManager) -> None:
    """``POST /api/ankle/assess``: a job (202), its result and files under ``/api/jobs/{id}``."""

    @app.post("/api/ankle/assess", status_code=202)
    def assess(req: AssessmentRequest, idempotency_key: IdempotencyKey = None):
        params = req.model_dump()
        with jobs.claim(idempotency_key, "ankle-assess", params) as earlier:
            if earlier is not None:
                return earlier.public()
            jobs.check_room()
            job = jobs.submit("ankle-assess", params, lambda j: run_assessment(req, j), key=idempotency_key)
        return job.public()
