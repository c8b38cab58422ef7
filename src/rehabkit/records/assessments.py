"""A patient's assessments and simulated ankle in the records: stored, listed, and the progress across them.

An assessment (:func:`rehabkit.mechanisms.ankle.assessment.assess_patient`) is stored with its results in human units
(:meth:`~rehabkit.mechanisms.ankle.assessment.Assessment.to_dict`), numbered per patient; :func:`assessment_progress`
lines them up, measure by measure, so that a clinician sees the range of motion, the stiffness and the stretch reflex
change over the weeks. A patient's simulated ankle (:mod:`rehabkit.patient`), kept with the patient, is what a
simulated session or assessment of this patient uses. Every change is audited.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from typing import Any

from rehabkit.errors import InvalidParameterError
from rehabkit.records.models import AssessmentRecord, PatientModelRecord, utc_now
from rehabkit.records.patients import _audit, _aware, _find

__all__ = [
    "AssessmentInfo",
    "store_assessment",
    "list_assessments",
    "assessment_progress",
    "set_patient_model",
    "get_patient_model",
    "clear_patient_model",
]


@dataclass(frozen=True)
class AssessmentInfo:
    """A stored assessment: its number for the patient, when, on what, and its results (human units)."""

    patient: str
    number: int
    performed_at: dt.datetime
    mode: int
    plant: str
    simulated: str | None
    results: dict

    def as_dict(self) -> dict[str, Any]:
        """For JSON.

        Examples
        --------
        >>> AssessmentInfo("P-1", 1, dt.datetime(2026, 12, 1, tzinfo=dt.UTC), 1, "model", None, {}).as_dict()["number"]
        1
        """
        return {"patient": self.patient, "number": self.number, "performed_at": self.performed_at.isoformat(),
                "mode": self.mode, "plant": self.plant, "simulated": self.simulated, "results": self.results}


def _info(row: AssessmentRecord, patient: str) -> AssessmentInfo:
    return AssessmentInfo(patient=patient, number=row.number, performed_at=_aware(row.performed_at), mode=row.mode,
                          plant=row.plant, simulated=row.simulated, results=row.results)  # fmt: skip


def store_assessment(db, identifier: str, assessment, *, actor: str, mode: int = 1, simulated: bool = True,
                     performed_at: dt.datetime | None = None) -> AssessmentInfo:  # fmt: skip
    """Store an assessment of the patient ``identifier``, numbered after the patient's last, with its audit entry.

    Parameters
    ----------
    db : Database
    identifier : str
    assessment : Assessment
        :func:`~rehabkit.mechanisms.ankle.assessment.assess_patient`'s result.
    actor : str
    mode : int
        The operating mode it ran in.
    simulated : bool
        Whether the patient was a simulated one (its name is kept), or the patient on the device.
    performed_at : datetime.datetime, optional
        When (UTC; now by default).

    Returns
    -------
    AssessmentInfo

    Raises
    ------
    NotFoundError
        No such patient.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.mechanisms.ankle.assessment import Assessment
    >>> from rehabkit.records import open_database
    >>> from rehabkit.records.patients import add_patient
    >>> folder = tempfile.TemporaryDirectory()
    >>> db = open_database(f"sqlite:///{folder.name}/r.db")
    >>> _ = add_patient(db, "P-1", actor="ana")
    >>> store_assessment(db, "P-1", Assessment("stiff", "model", 8.0, (), ()), actor="ana").number
    1
    >>> db.close(); folder.cleanup()
    """
    from sqlalchemy import func, select

    results = assessment.to_dict()
    when = utc_now() if performed_at is None else performed_at
    with db.transaction() as s:
        p = _find(s, identifier)
        last = s.scalar(select(func.max(AssessmentRecord.number)).where(AssessmentRecord.patient_id == p.id))
        row = AssessmentRecord(patient_id=p.id, number=(last or 0) + 1, performed_at=when, mode=int(mode),
                               plant=str(results["plant"])[:32],
                               simulated=str(results["patient"])[:200] if simulated else None, results=results)
        s.add(row)
        s.flush()
        _audit(s, actor, "create", "assessment", f"{p.identifier}/{row.number}", p.id,
               after={"number": row.number, "plant": row.plant, "simulated": row.simulated})  # fmt: skip
        return _info(row, p.identifier)


def list_assessments(db, identifier: str) -> list[AssessmentInfo]:
    """The patient's assessments, oldest first.

    Raises
    ------
    NotFoundError
        No such patient.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.mechanisms.ankle.assessment import Assessment
    >>> from rehabkit.records import open_database
    >>> from rehabkit.records.patients import add_patient
    >>> folder = tempfile.TemporaryDirectory()
    >>> db = open_database(f"sqlite:///{folder.name}/r.db")
    >>> _ = add_patient(db, "P-1", actor="ana")
    >>> for _ in range(2):
    ...     _ = store_assessment(db, "P-1", Assessment("stiff", "model", 8.0, (), ()), actor="ana")
    >>> [a.number for a in list_assessments(db, "P-1")]
    [1, 2]
    >>> db.close(); folder.cleanup()
    """
    from sqlalchemy import select

    with db.transaction() as s:
        p = _find(s, identifier)
        rows = s.scalars(select(AssessmentRecord).where(AssessmentRecord.patient_id == p.id)
                         .order_by(AssessmentRecord.number)).all()  # fmt: skip
        return [_info(r, p.identifier) for r in rows]


def assessment_progress(assessments: list[AssessmentInfo]) -> dict[str, list]:
    """The assessments' measures side by side, one list per measure (None where an assessment lacks it).

    ``number`` and ``date``, then per direction ``<direction> range (deg)`` and ``<direction> stiffness (N m/rad)``,
    and per stretch ``<direction> reflex threshold (deg/s)``, ``... catch (deg)``, ``... gain (N m s/rad)``.

    Examples
    --------
    >>> dorsiflexion = {"direction": "dorsiflexion", "rom_deg": -12.0, "stiffness_Nm_per_rad": 26.0}
    >>> a = AssessmentInfo("P-1", 1, dt.datetime(2026, 12, 1, tzinfo=dt.UTC), 1, "model", None,
    ...                    {"directions": [dorsiflexion], "spasticity": []})
    >>> assessment_progress([a])["dorsiflexion range (deg)"]
    [-12.0]
    """
    measures: dict[str, list] = {"number": [a.number for a in assessments],
                                 "date": [a.performed_at.date().isoformat() for a in assessments]}  # fmt: skip
    n = len(assessments)
    for k, a in enumerate(assessments):
        values = {}
        for d in a.results.get("directions", []):
            values[f"{d['direction']} range (deg)"] = d.get("rom_deg")
            values[f"{d['direction']} stiffness (N m/rad)"] = d.get("stiffness_Nm_per_rad")
        for sp in a.results.get("spasticity", []):
            if sp.get("found"):
                values[f"{sp['stretch']} reflex threshold (deg/s)"] = sp.get("speed_threshold_deg_s")
                values[f"{sp['stretch']} reflex catch (deg)"] = sp.get("catch_angle_deg")
                values[f"{sp['stretch']} reflex gain (N m s/rad)"] = sp.get("gain_Nm_s_per_rad")
        for key, value in values.items():
            measures.setdefault(key, [None] * n)[k] = value
    return measures


def set_patient_model(db, identifier: str, model, *, actor: str) -> None:
    """Keep ``model`` (a :class:`~rehabkit.patient.model.PatientModel`) as the patient's simulated ankle.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.patient import load_patient
    >>> from rehabkit.records import open_database
    >>> from rehabkit.records.patients import add_patient
    >>> folder = tempfile.TemporaryDirectory()
    >>> db = open_database(f"sqlite:///{folder.name}/r.db")
    >>> _ = add_patient(db, "P-1", actor="ana")
    >>> set_patient_model(db, "P-1", load_patient("stiff"), actor="ana")
    >>> get_patient_model(db, "P-1").joints[0].stiffness
    40.0
    >>> db.close(); folder.cleanup()
    """
    from rehabkit.patient.model import PatientModel, patient_toml

    if not isinstance(model, PatientModel):
        raise InvalidParameterError(f"a patient's model must be a PatientModel, got {type(model).__name__}")
    text = patient_toml(model)
    with db.transaction() as s:
        p = _find(s, identifier)
        row = s.get(PatientModelRecord, p.id)
        before = None if row is None else {"model": row.patient_toml}
        if row is None:
            row = PatientModelRecord(patient_id=p.id, patient_toml=text)
            s.add(row)
        row.patient_toml, row.updated_at = text, utc_now()
        _audit(s, actor, "update" if before else "create", "patient-model", p.identifier, p.id, before=before,
               after={"model": text})  # fmt: skip


def get_patient_model(db, identifier: str):
    """The patient's simulated ankle (:class:`~rehabkit.patient.model.PatientModel`), or None if none is kept.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.records import open_database
    >>> from rehabkit.records.patients import add_patient
    >>> folder = tempfile.TemporaryDirectory()
    >>> db = open_database(f"sqlite:///{folder.name}/r.db")
    >>> _ = add_patient(db, "P-1", actor="ana")
    >>> get_patient_model(db, "P-1") is None
    True
    >>> db.close(); folder.cleanup()
    """
    from rehabkit.patient.model import patient_from_toml

    with db.transaction() as s:
        p = _find(s, identifier)
        row = s.get(PatientModelRecord, p.id)
        if row is None:
            return None
        return patient_from_toml(row.patient_toml, name=p.identifier)


def clear_patient_model(db, identifier: str, *, actor: str) -> None:
    """Forget the patient's simulated ankle.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.patient import load_patient
    >>> from rehabkit.records import open_database
    >>> from rehabkit.records.patients import add_patient
    >>> folder = tempfile.TemporaryDirectory()
    >>> db = open_database(f"sqlite:///{folder.name}/r.db")
    >>> _ = add_patient(db, "P-1", actor="ana")
    >>> set_patient_model(db, "P-1", load_patient("normal"), actor="ana")
    >>> clear_patient_model(db, "P-1", actor="ana")
    >>> get_patient_model(db, "P-1") is None
    True
    >>> db.close(); folder.cleanup()
    """
    with db.transaction() as s:
        p = _find(s, identifier)
        row = s.get(PatientModelRecord, p.id)
        if row is not None:
            _audit(s, actor, "delete", "patient-model", p.identifier, p.id, before={"model": row.patient_toml})
            s.delete(row)
