"""Assessment on the robot against the simulated patients' true parameters: range of motion within 1 deg, stiffness
and the spasticity's speed threshold within 10 %, for a stiff, a normal and a spastic patient."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle import load_ankle
from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient, ramp_reference
from rehabkit.patient import load_patient
from rehabkit.reports.assessment import truth_of
from tests.studies.support import run_cli


@pytest.fixture(scope="module")
def assessments():
    g = load_ankle("prototype")
    out = {}
    for name in ("normal", "stiff", "spastic"):
        patient = load_patient(name)
        out[name] = (patient, assess_patient(g, 1, patient, AssessmentOptions(axes=(0,))))
    return out


@pytest.mark.parametrize("name", ["normal", "stiff", "spastic"])
def test_range_of_motion_and_stiffness_match_the_patients_own(assessments, name):
    patient, a = assessments[name]
    truth = truth_of(a, patient)["directions"]
    assert [d.name for d in a.directions] == ["plantarflexion", "dorsiflexion"]
    for d in a.directions:
        assert d.reached_threshold
        t = truth[d.name]
        assert abs(math.degrees(d.rom) - t["rom_deg"]) <= 1.0, (d.name, math.degrees(d.rom), t)
        assert d.stiffness == pytest.approx(t["stiffness_Nm_per_rad"], rel=0.10), (d.name, d.stiffness, t)
    # the patients differ as they should: the stiff one stiffest with the narrowest range
    assert a.directions[1].stiffness > 0.0


def test_the_assessment_tells_the_three_patients_apart(assessments):
    rom = {n: math.degrees(a.directions[0].rom) for n, (_, a) in assessments.items()}
    stiffness = {n: a.directions[0].stiffness for n, (_, a) in assessments.items()}
    assert rom["stiff"] < rom["spastic"] < rom["normal"]
    assert stiffness["stiff"] > stiffness["spastic"] > stiffness["normal"]


def test_spasticity_is_found_where_the_patient_has_it_and_nowhere_else(assessments):
    patient, a = assessments["spastic"]
    found = {s.name: s for s in a.spasticity}
    reflex = patient.spasticity[0]
    s = found["dorsiflexion"]  # the plantarflexors, stretched by dorsiflexion
    assert s.found
    assert s.speed_threshold == pytest.approx(reflex.speed_threshold, rel=0.10)
    assert abs(math.degrees(s.catch_angle - reflex.catch_angle)) <= 1.0
    assert s.gain == pytest.approx(reflex.gain, rel=0.15)
    assert not found["plantarflexion"].found
    # the resistance grows with the speed past the threshold: a velocity-dependent reflex, not a stiffness
    caught = np.isfinite(s.catch_angles)
    assert np.all(np.diff(s.resistance[caught]) > 0.0)
    for name in ("normal", "stiff"):
        assert not any(x.found for x in assessments[name][1].spasticity)


def test_inversion_eversion_is_assessed_in_mode_2():
    """The stiff patient's inversion-eversion range lies within the robot's (22 deg each way); the normal patient's
    eversion (25 deg at 8 N m) does not, and its ramp ends at the robot's range, saying so."""
    patient = load_patient("stiff")
    a = assess_patient(load_ankle("prototype"), 2, patient, AssessmentOptions(spasticity=False))
    truth = truth_of(a, patient)["directions"]
    assert [d.name for d in a.directions] == ["eversion", "inversion"]
    for d in a.directions:
        assert abs(math.degrees(d.rom) - truth[d.name]["rom_deg"]) <= 1.0
        assert d.stiffness == pytest.approx(truth[d.name]["stiffness_Nm_per_rad"], rel=0.10)
    normal = assess_patient(load_ankle("prototype"), 2, load_patient("normal"), AssessmentOptions(spasticity=False))
    assert [d.reached_threshold for d in normal.directions] == [False, True]
    assert math.isnan(normal.directions[0].rom) and normal.to_dict()["directions"][0]["rom_deg"] is None


def test_an_axis_the_mode_cannot_move_is_refused():
    with pytest.raises(InvalidParameterError, match="cannot be assessed in mode 2"):
        assess_patient(load_ankle("prototype"), 2, load_patient("normal"), AssessmentOptions(axes=(0,)))


def test_a_ramp_is_smooth_at_constant_speed_and_ends_where_asked():
    ref = ramp_reference(2, math.radians(5.0), math.radians(-10.0), math.radians(6.0))
    assert ref.angles[0, 2] == pytest.approx(math.radians(5.0))
    assert ref.angles[-1, 2] == pytest.approx(math.radians(-10.0))
    assert np.degrees(ref.rates[:, 2]).min() == pytest.approx(-6.0)
    np.testing.assert_allclose(np.gradient(ref.angles[:, 2], 1e-3), ref.rates[:, 2], atol=1e-3)
    with pytest.raises(InvalidParameterError, match="too short for its speed"):
        ramp_reference(0, 0.0, 0.01, math.radians(15.0))


def test_the_command_line_writes_the_assessment_and_its_report(tmp_path):
    out = tmp_path / "assessment"
    result = run_cli("ankle", "assess", "--simulated-patient", "stiff", "--speeds", "6,12", "--out", str(out),
                     "--json", cwd=tmp_path)  # fmt: skip
    payload = json.loads(result.stdout)
    assert [d["direction"] for d in payload["directions"]] == ["plantarflexion", "dorsiflexion", "adduction",
                                                               "abduction"]  # fmt: skip
    saved = json.loads((out / "assessment.json").read_text())
    assert saved["truth"]["directions"]["plantarflexion"]["rom_deg"] == pytest.approx(
        payload["directions"][0]["rom_deg"], abs=1.0)
    assert "Range of motion and stiffness" in (out / "report.html").read_text()
    assert (out / "spasticity.png").stat().st_size > 1000


@pytest.mark.parametrize(("args", "message"), [
    (["--speeds", "3,fast"], "--speeds must be numbers"),
    (["--speeds", "90"], "spasticity speed = 90 deg/s is beyond"),
    (["--simulated-patient", "nobody"], "patient must be one of"),
])  # fmt: skip
def test_bad_input_gets_one_line(args, message, tmp_path):
    result = run_cli("ankle", "assess", *args, cwd=tmp_path, code=2)
    assert message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
