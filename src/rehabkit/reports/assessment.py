"""The report of an assessment on the ankle robot: range of motion, stiffness and spasticity, with plots.

:func:`write_assessment` writes ``assessment.json`` (the results in human units) and ``report.html`` with the
plots of :func:`rehabkit.viz.assessment.plot_assessment`; with the simulated patient's true values it shows them
side by side.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from rehabkit.io import atomic_write_text
from rehabkit.mechanisms.ankle.assessment import Assessment
from rehabkit.patient.model import PatientModel
from rehabkit.patient.truth import true_range_of_motion, true_stiffness
from rehabkit.reports.html import write_html_report
from rehabkit.viz.assessment import plot_assessment

__all__ = ["truth_of", "write_assessment"]


def truth_of(assessment: Assessment, patient: PatientModel) -> dict:
    """The simulated patient's true values for each result of ``assessment``, in its units (deg, N m/rad, deg/s).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient
    >>> from rehabkit.patient import load_patient
    >>> p = load_patient("stiff")
    >>> a = assess_patient(load_ankle("prototype"), 1, p, AssessmentOptions(axes=(0,), spasticity=False))
    >>> round(truth_of(a, p)["directions"]["plantarflexion"]["rom_deg"], 2)
    14.92
    """
    directions = {}
    for d in assessment.directions:
        joint = patient.joints[d.axis]
        rom = true_range_of_motion(joint, d.direction, assessment.threshold)
        directions[d.name] = {"rom_deg": math.degrees(rom),
                              "stiffness_Nm_per_rad": true_stiffness(joint, d.direction, d.start, rom)}  # fmt: skip
    spastic = {}
    for s in assessment.spasticity:
        reflex = next((r for r in patient.spasticity if r.axis == s.axis and r.direction == s.direction), None)
        spastic[s.name] = None if reflex is None else {
            "speed_threshold_deg_s": math.degrees(reflex.speed_threshold), "gain_Nm_s_per_rad": reflex.gain,
            "catch_angle_deg": math.degrees(reflex.catch_angle)}  # fmt: skip
    return {"directions": directions, "spasticity": spastic}


def _num(v, fmt=".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def write_assessment(folder: str | Path, assessment: Assessment, patient: PatientModel | None = None) -> dict:
    """``assessment.json``, the plots and ``report.html`` of ``assessment`` in ``folder``; returns the files.

    Parameters
    ----------
    folder : str or Path
    assessment : Assessment
    patient : PatientModel, optional
        The simulated patient: its true values are shown beside the measured ones.

    Returns
    -------
    dict
        name -> path.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient
    >>> from rehabkit.patient import load_patient
    >>> p = load_patient("stiff")
    >>> a = assess_patient(load_ankle("prototype"), 1, p, AssessmentOptions(axes=(0,), spasticity=False))
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     sorted(write_assessment(folder, a, p))
    ['assessment', 'range_of_motion', 'report']
    """
    out = Path(folder)
    data = assessment.to_dict()
    truth = truth_of(assessment, patient) if patient is not None else None
    if truth is not None:
        data["truth"] = truth
    files = {"assessment": str(atomic_write_text(out / "assessment.json", json.dumps(data, indent=2) + "\n"))}
    figures = plot_assessment(assessment, out)
    for f in figures:
        files[f.stem] = str(f)
    rows = []
    for d in data["directions"]:
        t = truth["directions"][d["direction"]] if truth else {}
        rows.append([d["direction"], _num(d["rom_deg"]), _num(t.get("rom_deg")), _num(d["stiffness_Nm_per_rad"], ".1f"),
                     _num(t.get("stiffness_Nm_per_rad"), ".1f")])  # fmt: skip
    spastic_rows = []
    for s in data["spasticity"]:
        t = (truth["spasticity"].get(s["stretch"]) if truth else None) or {}
        spastic_rows.append([s["stretch"], "yes" if s["found"] else "no", _num(s["speed_threshold_deg_s"]),
                             _num(t.get("speed_threshold_deg_s")), _num(s["catch_angle_deg"]),
                             _num(t.get("catch_angle_deg")), _num(s["gain_Nm_s_per_rad"], ".1f"),
                             _num(t.get("gain_Nm_s_per_rad"), ".1f")])  # fmt: skip
    summary = {"patient": assessment.patient, "plant": assessment.plant,
               "range-of-motion threshold (N m)": assessment.threshold}  # fmt: skip
    tables = [("Range of motion and stiffness", ["direction", "range (deg)", "true (deg)", "stiffness (N m/rad)",
                                                 "true (N m/rad)"], rows)]  # fmt: skip
    if spastic_rows:
        tables.append(("Spasticity (stretching toward)", ["direction", "reflex found", "speed threshold (deg/s)",
                                                          "true", "catch (deg)", "true", "gain (N m s/rad)", "true"],
                       spastic_rows))  # fmt: skip
    notes = ["Every value is measured by the robot without a force sensor: the torque is estimated from the "
             "actuators' observers and the mechanism's statics. A slow ramp (2 deg/s) per direction ends where the "
             f"resisting torque reaches {assessment.threshold:g} N m; the stiffness is the slope of that torque "
             "against "
             "the angle over the ramp. Ramps at several speeds find the velocity-dependent resistance beyond the slow "
             "ramp's: its catch angle and, from the speeds that caught, the reflex's speed threshold and gain."]
    if truth is not None:
        notes.append("The patient is simulated: its true values, from its model, are shown beside the measured ones.")
    files["report"] = str(write_html_report(out / "report.html", f"Assessment of {assessment.patient}", summary,
                                            figures=figures, notes=notes, tables=tables))  # fmt: skip
    return files
