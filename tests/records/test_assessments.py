"""A patient's assessments and simulated ankle in the records, on both databases: stored, numbered, listed in
order, lined up as progress, audited, and gone with the patient."""

from __future__ import annotations

import datetime as dt

import pytest

from rehabkit.errors import InvalidParameterError, NotFoundError
from rehabkit.records.assessments import (
    assessment_progress,
    clear_patient_model,
    get_patient_model,
    list_assessments,
    set_patient_model,
    store_assessment,
)
from rehabkit.records.patients import add_patient, audit_log, delete_patient


@pytest.fixture(scope="module")
def assessed():
    """The stiff patient's plantar/dorsiflexion range and stiffness, assessed on the model plant (no spasticity)."""
    from rehabkit.mechanisms.ankle import load_ankle
    from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient
    from rehabkit.patient import load_patient

    return assess_patient(load_ankle("prototype"), 1, load_patient("stiff"), AssessmentOptions(axes=(0,),
                                                                                                spasticity=False))


def test_assessments_are_numbered_listed_and_lined_up_as_progress(db, assessed):
    add_patient(db, "P-1", actor="ana")
    first = dt.datetime(2026, 11, 2, 9, tzinfo=dt.UTC)
    store_assessment(db, "P-1", assessed, actor="ana", performed_at=first)
    second = store_assessment(db, "P-1", assessed, actor="ben", performed_at=first + dt.timedelta(days=14))
    assert second.number == 2 and second.simulated == "stiff" and second.plant == "model"
    stored = list_assessments(db, "P-1")
    assert [a.number for a in stored] == [1, 2] and stored[0].performed_at == first
    progress = assessment_progress(stored)
    assert progress["date"] == ["2026-11-02", "2026-11-16"]
    rom = assessed.to_dict()["directions"][0]
    assert progress[f"{rom['direction']} range (deg)"] == [rom["rom_deg"]] * 2
    assert [e["action"] for e in audit_log(db, "P-1") if e["entity"] == "assessment"] == ["create", "create"]
    with pytest.raises(NotFoundError, match="no patient 'P-2'"):
        store_assessment(db, "P-2", assessed, actor="ana")


def test_a_patients_simulated_ankle_is_kept_replaced_and_cleared(db):
    from rehabkit.patient import load_patient

    add_patient(db, "P-1", actor="ana")
    assert get_patient_model(db, "P-1") is None
    set_patient_model(db, "P-1", load_patient("spastic"), actor="ana")
    model = get_patient_model(db, "P-1")
    assert model.spasticity == load_patient("spastic").spasticity and model.name == "spastic"
    set_patient_model(db, "P-1", load_patient("stiff"), actor="ana")
    assert get_patient_model(db, "P-1").joints == load_patient("stiff").joints
    clear_patient_model(db, "P-1", actor="ana")
    assert get_patient_model(db, "P-1") is None
    actions = [e["action"] for e in audit_log(db, "P-1") if e["entity"] == "patient-model"]
    assert sorted(actions) == ["create", "delete", "update"]
    with pytest.raises(InvalidParameterError, match="must be a PatientModel"):
        set_patient_model(db, "P-1", "stiff", actor="ana")


def test_deleting_a_patient_deletes_their_assessments_and_model(db, assessed):
    from rehabkit.patient import load_patient

    add_patient(db, "P-1", actor="ana")
    store_assessment(db, "P-1", assessed, actor="ana")
    set_patient_model(db, "P-1", load_patient("normal"), actor="ana")
    delete_patient(db, "P-1", actor="ana")
    add_patient(db, "P-1", actor="ana")
    assert list_assessments(db, "P-1") == [] and get_patient_model(db, "P-1") is None
    assert db.integrity_problems() == []


def test_the_progress_report_lines_up_the_assessments_with_a_plot(db, assessed, tmp_path):
    from rehabkit.reports.progress import progress_report

    add_patient(db, "P-1", actor="ana")
    store_assessment(db, "P-1", assessed, actor="ana", performed_at=dt.datetime(2026, 11, 2, 9, tzinfo=dt.UTC))
    store_assessment(db, "P-1", assessed, actor="ana", performed_at=dt.datetime(2026, 11, 16, 9, tzinfo=dt.UTC))
    files = progress_report(db, "P-1", tmp_path / "report")
    page = (tmp_path / "report" / "progress.html").read_text(encoding="utf-8")
    assert "Assessments (range of motion, stiffness, stretch reflex)" in page
    assert "#2 2026-11-16" in page and "plantarflexion range (deg)" in page
    assert (tmp_path / "report" / "assessments.png").read_bytes()[:4] == b"\x89PNG"
    assert "assessments" in files and (tmp_path / "report" / "progress.pdf").read_bytes()[:4] == b"%PDF"
