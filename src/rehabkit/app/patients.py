"""The console's patients: their records, limits, sessions and progress reports, for a signed-in therapist.

Every route here needs a signed-in session (:mod:`rehabkit.app.accounts`): anonymous requests get 401, and a
request that changes something without the CSRF token 403. A patient is named in the path by the clinic's
identifier; a session by its number *and* its patient, so that a number of another patient's session is 404, not
that session. Every therapist sees every patient of the clinic (a clinic shares its patients between its
therapists); deleting a patient with everything that belongs to them is an administrator's act.

Limits are given and shown as a clinician reads them: angles in degrees, a carriage's speed in mm/s, the
interaction load in N (SI inside, as everywhere in rehabkit).

A session for a patient (``POST /api/patients/{id}/sessions``) is a job of kind ``patient-session``: the programme is
checked against the patient's limits before the job is queued (400 naming the limit), runs on the model plant
within the patient's supervisor limits, and is stored with its full record in one transaction when it ends, with
the signed-in therapist as the one who ran it. Jobs that name a patient, their results and files, are served to
signed-in sessions only.
"""

from __future__ import annotations

import datetime as dt
import math
from typing import Literal

from fastapi import HTTPException, Request
from pydantic import BaseModel, ConfigDict, Field, field_validator

from rehabkit.app.accounts import SignedIn
from rehabkit.app.assessment_services import AssessmentRequest
from rehabkit.app.jobs import Job
from rehabkit.app.server import IdempotencyKey
from rehabkit.app.services import TherapyRequest

__all__ = ["register", "PatientFields", "PatientChanges", "LimitValue", "TemplateRequest", "run_patient_session"]


class PatientFields(BaseModel):
    """A new patient (as ``rehabkit patient add``)."""

    model_config = ConfigDict(extra="forbid")
    identifier: str = Field(max_length=64)
    name: str | None = Field(None, max_length=200)
    date_of_birth: str | None = Field(None, max_length=10, description="YYYY-MM-DD")
    affected_side: str | None = Field(None, max_length=16)
    notes: str = Field("", max_length=10000)


class PatientChanges(BaseModel):
    """The fields to change (those given)."""

    model_config = ConfigDict(extra="forbid")
    name: str | None = Field(None, max_length=200)
    date_of_birth: str | None = Field(None, max_length=10)
    affected_side: str | None = Field(None, max_length=16)
    notes: str | None = Field(None, max_length=10000)


class LimitValue(BaseModel):
    """A limit in human units (deg, mm/s, N): the hard value stops a session, the soft one slows the programme."""

    model_config = ConfigDict(extra="forbid")
    hard: float
    soft: float | None = None

    @field_validator("hard", "soft")
    @classmethod
    def _finite(cls, v):
        if v is not None and not math.isfinite(v):
            raise ValueError("must be a finite number")
        return v


class TemplateRequest(TherapyRequest):
    """A programme to keep in the clinic's library: the therapy request's programme fields, a name."""

    name: str = Field(max_length=200)
    replace: bool = False


class PatientAssessmentRequest(AssessmentRequest):
    """An assessment of the patient: of their own simulated ankle unless ``simulated_patient`` names one."""

    simulated_patient: Literal["normal", "stiff", "spastic"] | None = None


class PatientModelRequest(BaseModel):
    """The patient's simulated ankle: a built-in one, or a patient TOML (``docs/assessment.md``)."""

    model_config = ConfigDict(extra="forbid")
    builtin: Literal["normal", "stiff", "spastic"] | None = None
    toml: str | None = Field(None, max_length=20000)


def _db(request: Request):
    return request.app.state.records.db


def run_patient_session(req: TherapyRequest, job: Job, prepared, records, patient: str, therapist: str) -> dict:
    """The ``patient-session`` job: the therapy job within the patient's limits, then the session stored."""
    from rehabkit.app.services import run_therapy
    from rehabkit.records.patients import get_patient, supervisor_limits_for
    from rehabkit.records.sessions import store_session

    db = records.db
    info = get_patient(db, patient)
    started_at = dt.datetime.now(dt.UTC)
    kept = {}

    def store(session) -> None:
        job.report(0.65, "storing the session in the records")
        stored = store_session(db, info.identifier, session, actor=therapist, started_at=started_at,
                               therapist=therapist)  # fmt: skip
        kept.update(patient=stored.patient, number=stored.number)

    out = run_therapy(req, job, prepared, limits=supervisor_limits_for(info, prepared[0]), on_session=store)
    return {**out, "stored_session": kept}


def register(app, jobs, admission) -> None:
    """The patient routes (see the module)."""
    from rehabkit.app.services import prepare_therapy
    from rehabkit.records import patients as pt
    from rehabkit.records import sessions as ss

    @app.get("/api/patients")
    def patients_list(account: SignedIn, request: Request, search: str | None = None):
        """The patients, by identifier; ``search``: a part of the identifier or the name."""
        return {"patients": [p.as_dict() for p in pt.list_patients(_db(request), search)]}

    @app.post("/api/patients", status_code=201)
    def patients_add(req: PatientFields, account: SignedIn, request: Request):
        """Add a patient (the name may be left out, so that the records are pseudonymised)."""
        return pt.add_patient(
            _db(request),
            req.identifier,
            name=req.name,
            date_of_birth=req.date_of_birth,
            affected_side=req.affected_side,
            notes=req.notes,
            actor=account.username,
        ).as_dict()

    @app.get("/api/patients/{identifier}")
    def patients_show(identifier: str, account: SignedIn, request: Request):
        """A patient, their limits (human units) and the number of their sessions."""
        return pt.get_patient(_db(request), identifier).as_dict()

    @app.patch("/api/patients/{identifier}")
    def patients_edit(identifier: str, req: PatientChanges, account: SignedIn, request: Request):
        """Change the fields given (audited)."""
        changes = req.model_dump(exclude_unset=True)
        return pt.edit_patient(_db(request), identifier, actor=account.username, **changes).as_dict()

    @app.delete("/api/patients/{identifier}")
    def patients_delete(identifier: str, account: SignedIn, request: Request):
        """Delete a patient with every session and limit (administrators only; the audit log keeps that it
        happened, without the patient's data)."""
        if not account.is_administrator:
            raise HTTPException(403, f"therapist {account.username!r}: deleting a patient needs an administrator")
        return pt.delete_patient(_db(request), identifier, actor=account.username)

    @app.put("/api/patients/{identifier}/limits/{quantity}")
    def patients_set_limit(identifier: str, quantity: str, req: LimitValue, account: SignedIn, request: Request):
        """Set one limit (deg, mm/s or N) and give back the patient."""
        hard, soft = pt.limit_from_human_units(quantity, req.hard, req.soft)
        return pt.set_limit(_db(request), identifier, quantity, hard, soft, actor=account.username).as_dict()

    @app.delete("/api/patients/{identifier}/limits/{quantity}")
    def patients_clear_limit(identifier: str, quantity: str, account: SignedIn, request: Request):
        """Clear one limit (the robot's own then holds)."""
        return pt.clear_limit(_db(request), identifier, quantity, actor=account.username).as_dict()

    @app.get("/api/patients/{identifier}/sessions")
    def patients_sessions(identifier: str, account: SignedIn, request: Request):
        """The patient's stored sessions, oldest first (without their records)."""
        return {"sessions": [_shown(s) for s in ss.list_sessions(_db(request), identifier)]}

    @app.get("/api/patients/{identifier}/sessions/{number}")
    def patients_session(identifier: str, number: int, account: SignedIn, request: Request):
        """One stored session of the patient (404 if the number is another patient's): its row, its programme,
        and its range of motion reached."""
        info, record = ss.load_session(_db(request), identifier, number)
        return {**info.as_dict(), "ticks": len(record)}

    @app.post("/api/patients/{identifier}/sessions", status_code=202)
    async def patients_run(identifier: str, req: TherapyRequest, account: SignedIn, request: Request,
                           idempotency_key: IdempotencyKey = None):  # fmt: skip
        """Run a session for the patient on the model plant (a job): refused (400, naming the limit) if the
        programme goes beyond the patient's limits; stored with its full record when it ends."""
        if req.plant != "model":
            raise HTTPException(400, f"plant = {req.plant!r}: a patient's session runs on the model plant here (or "
                                     "on the device, from the therapy page)")  # fmt: skip
        if req.inject_fault:
            raise HTTPException(400, "inject_fault: a patient's session is not a fault rehearsal")
        records = request.app.state.records
        info = pt.get_patient(records.db, identifier)
        params = {**req.model_dump(), "patient": info.identifier, "therapist": account.username}
        with jobs.claim(idempotency_key, "patient-session", params) as earlier:
            if earlier is not None:
                return earlier.public()
            jobs.check_room()

            def prepare():
                prepared = prepare_therapy(req)
                pt.check_session_against_limits(info, prepared[2], prepared[3])
                return prepared

            prepared = await admission.run(prepare)
            job = jobs.submit("patient-session", params,
                              lambda j: run_patient_session(req, j, prepared, records, info.identifier,
                                                            account.username),
                              key=idempotency_key)  # fmt: skip
        return job.public()

    from rehabkit.records import programmes as pg

    @app.get("/api/programmes")
    def programmes_list(account: SignedIn, request: Request):
        """The clinic's library of programmes (degrees, rep/min, s)."""
        return {"programmes": [t.as_dict() for t in pg.list_templates(_db(request))]}

    @app.post("/api/programmes", status_code=201)
    def programmes_save(req: TemplateRequest, account: SignedIn, request: Request):
        """Keep the request's programme in the library under ``name`` (``replace``: one of that name)."""
        return pg.save_template(_db(request), req.name, req.programme(), actor=account.username,
                                replace=req.replace).as_dict()  # fmt: skip

    @app.delete("/api/programmes/{name}")
    def programmes_delete(name: str, account: SignedIn, request: Request):
        """Delete a programme of the library."""
        pg.delete_template(_db(request), name, actor=account.username)
        return {"deleted": name}

    from rehabkit.app.assessment_services import run_assessment
    from rehabkit.records import assessments as asm

    @app.get("/api/patients/{identifier}/assessments")
    def patients_assessments(identifier: str, account: SignedIn, request: Request):
        """The patient's assessments, oldest first, and their measures side by side (the progress)."""
        found = asm.list_assessments(_db(request), identifier)
        return {"assessments": [a.as_dict() for a in found], "progress": asm.assessment_progress(found)}

    @app.post("/api/patients/{identifier}/assessments", status_code=202)
    def patients_assess(identifier: str, req: PatientAssessmentRequest, account: SignedIn, request: Request,
                        idempotency_key: IdempotencyKey = None):  # fmt: skip
        """Assess the patient's simulated ankle (a job) and store the results in their records."""
        from rehabkit.patient import load_patient

        records = request.app.state.records
        info = pt.get_patient(records.db, identifier)
        model = asm.get_patient_model(records.db, info.identifier) if req.simulated_patient is None else \
            load_patient(req.simulated_patient)  # fmt: skip
        if model is None:
            raise HTTPException(400, f"patient {info.identifier}: no simulated ankle kept; set one (PUT "
                                     f"/api/patients/{info.identifier}/model) or name one in simulated_patient")
        params = {**req.model_dump(), "patient": info.identifier, "therapist": account.username}

        def store(result) -> dict:
            stored = asm.store_assessment(records.db, info.identifier, result, actor=account.username,
                                          mode=req.mode)  # fmt: skip
            return {"patient": stored.patient, "number": stored.number}

        with jobs.claim(idempotency_key, "patient-assessment", params) as earlier:
            if earlier is not None:
                return earlier.public()
            jobs.check_room()
            job = jobs.submit("patient-assessment", params, lambda j: run_assessment(req, j, model, store),
                              key=idempotency_key)  # fmt: skip
        return job.public()

    @app.get("/api/patients/{identifier}/model")
    def patients_model(identifier: str, account: SignedIn, request: Request):
        """The patient's simulated ankle as TOML (null: none kept)."""
        from rehabkit.patient import patient_toml

        found = asm.get_patient_model(_db(request), identifier)
        return {"patient": identifier, "toml": None if found is None else patient_toml(found)}

    @app.put("/api/patients/{identifier}/model")
    def patients_set_model(identifier: str, req: PatientModelRequest, account: SignedIn, request: Request):
        """Keep a simulated ankle for the patient: ``builtin`` or ``toml`` (one of them)."""
        from rehabkit.patient import load_patient, patient_toml
        from rehabkit.patient.model import patient_from_toml

        if (req.builtin is None) == (req.toml is None):
            raise HTTPException(422, "give either builtin or toml")
        if req.builtin is not None:
            model = load_patient(req.builtin)
        else:
            model = patient_from_toml(req.toml, name=identifier, source="the patient's TOML")
        asm.set_patient_model(_db(request), identifier, model, actor=account.username)
        return {"patient": identifier, "toml": patient_toml(model)}

    @app.post("/api/patients/{identifier}/report", status_code=202)
    def patients_report(identifier: str, account: SignedIn, request: Request):
        """Make the patient's progress report (a job): ``progress.html`` and the printable ``progress.pdf``."""
        from rehabkit.reports.progress import progress_report

        records = request.app.state.records
        info = pt.get_patient(records.db, identifier)

        def make(job: Job) -> dict:
            job.report(0.1, "reading the sessions")
            files = progress_report(records.db, info.identifier, job.folder)
            for path in files.values():
                job.file(path.rsplit("/", 1)[-1])
            return {"patient": info.identifier, "report": f"/api/jobs/{job.id}/files/progress.html",
                    "pdf": f"/api/jobs/{job.id}/files/progress.pdf"}  # fmt: skip

        return jobs.submit("patient-report", {"patient": info.identifier}, make).public()


def _shown(s) -> dict:
    d = s.as_dict()
    d.pop("programme_toml", None)
    return d
