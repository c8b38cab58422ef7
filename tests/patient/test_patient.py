"""The simulated patient: its TOML files, its bounds, and the compiled torque against the readable one."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from rehabkit.errors import InvalidParameterError
from rehabkit.patient import (
    BUILTIN_PATIENTS,
    Effort,
    PassiveJoint,
    PatientModel,
    Spasticity,
    Tremor,
    _kernels,
    load_patient,
    patient_from_mapping,
    patient_params,
    patient_toml,
    patient_torque,
)
from rehabkit.patient.truth import true_range_of_motion, true_stiffness


@pytest.mark.parametrize("name", BUILTIN_PATIENTS)
def test_each_builtin_patient_round_trips_through_its_toml(name, tmp_path):
    patient = load_patient(name)
    assert patient_from_mapping(tomllib.loads(patient_toml(patient))) == patient
    path = tmp_path / "mine.toml"
    path.write_text(patient_toml(patient))
    assert load_patient(path) == patient


def test_the_three_patients_differ_as_their_names_say():
    normal, stiff, spastic = (load_patient(n) for n in ("normal", "stiff", "spastic"))
    assert stiff.joints[0].stiffness > spastic.joints[0].stiffness > normal.joints[0].stiffness
    assert not normal.spasticity and not stiff.spasticity and len(spastic.spasticity) == 1
    # the stiff patient's range is the narrowest at the assessment's 8 N m
    roms = [true_range_of_motion(p.joints[0], +1, 8.0) for p in (normal, stiff, spastic)]
    assert roms[1] < roms[2] < roms[0]


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"passive": {"flexion-extension": {"stiffness_Nm_per_rad": -1.0}}}, "passive stiffness = -1 N m/rad"),
        ({"passive": {"flexion-extension": {"lower_deg": 10.0}}}, "passive upper wall"),
        ({"passive": {"flexion-extension": {"stifness_Nm_per_rad": 1.0}}}, "unknown keys ['stifness_Nm_per_rad']"),
        ({"effort": [{"axis": "knee", "kind": "follow"}]}, "axis must be one of"),
        ({"effort": [{"axis": "flexion-extension", "kind": "follow", "torque_Nm": "a lot"}]}, "must be a number"),
        ({"spasticity": [{"axis": "flexion-extension", "direction": 0}]}, "direction must be +1 or -1"),
        ({"limits": {"interaction_torque_Nm": 10.0, "soft_interaction_torque_Nm": 12.0}}, "not inside its hard"),
        ({"tremor": {"axis": "flexion-extension"}}, "must be an array of tables"),
        ({"mass": 70}, "unknown keys ['mass']"),
    ],
)
def test_a_bad_patient_file_gets_one_line_naming_the_quantity(data, message):
    with pytest.raises(InvalidParameterError) as err:
        patient_from_mapping(data)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_an_unreadable_patient_file_is_one_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(InvalidParameterError, match="cannot be read"):
        load_patient(bad)
    with pytest.raises(InvalidParameterError, match="patient must be one of"):
        load_patient(tmp_path / "missing.toml")


def _everything() -> PatientModel:
    joints = tuple(PassiveJoint(neutral=0.05 * i, stiffness=10.0 + i, lower=-0.4, upper=0.5, wall_torque=1.0 + i,
                                wall_width=0.07, damping=0.3) for i in range(3))  # fmt: skip
    return PatientModel(
        "everything",
        joints,  # type: ignore[arg-type]
        efforts=(Effort(0, "follow", 5.0), Effort(1, "sine", 3.0, 0.5, 1.0, 9.0), Effort(2, "constant", -2.0)),
        spasticity=(Spasticity(0, -1, -0.05, 0.07, 40.0), Spasticity(2, 1, 0.1, 0.2, 10.0)),
        tremor=(Tremor(1, 0.4, 5.0),),
    )


def test_the_compiled_torque_is_the_readable_one():
    rng = np.random.default_rng(7)
    rates = rng.normal(0.0, 0.2, (50, 3))
    phase = np.array([0.0, 1.0])
    params = patient_params(_everything(), rates, phase)
    out = np.empty(3)
    for _ in range(400):
        t = float(rng.uniform(0.0, 12.0))
        phase[0] = float(rng.uniform(0.0, 55.0))  # past the rows too: the last row holds
        psi = rng.uniform(-0.6, 0.6, 3)
        w = rng.normal(0.0, 0.4, 3)
        _kernels.patient_torque_into(t, *psi, *w, params, out)
        np.testing.assert_allclose(out, patient_torque(params, t, psi, w), rtol=1e-12, atol=1e-12)


def test_the_reflex_fires_only_past_its_catch_and_above_its_speed():
    s = Spasticity("flexion-extension", -1, math.radians(-5.0), math.radians(4.0), 40.0)
    fast, slow = math.radians(-10.0), math.radians(-3.0)
    assert float(s.torque(math.radians(-6.0), fast)) == pytest.approx(40.0 * math.radians(6.0))
    assert float(s.torque(math.radians(-4.0), fast)) == 0.0  # before the catch
    assert float(s.torque(math.radians(-6.0), slow)) == 0.0  # below the speed threshold
    assert float(s.torque(math.radians(-6.0), -fast)) == 0.0  # moving the other way: no stretch


def test_a_follow_effort_pushes_the_way_the_programme_moves_at_its_phase():
    rates = np.zeros((10, 3))
    rates[:5, 0] = math.radians(10.0)
    rates[5:, 0] = -math.radians(10.0)
    phase = np.array([2.0, 1.0])
    params = patient_params(PatientModel(efforts=(Effort("flexion-extension", "follow", 6.0),)), rates, phase)
    zero = np.zeros(3)
    assert patient_torque(params, 0.0, zero, zero)[0] == pytest.approx(6.0 * math.tanh(5.0))
    phase[0] = 7.0  # the programme turned back: so does the push
    assert patient_torque(params, 0.0, zero, zero)[0] == pytest.approx(-6.0 * math.tanh(5.0))


def test_the_true_stiffness_of_a_spring_is_its_stiffness_and_the_walls_add_to_it():
    joint = PassiveJoint(stiffness=20.0, wall_torque=0.0)
    assert true_stiffness(joint, -1, 0.0, -0.3) == pytest.approx(20.0)
    walled = PassiveJoint(stiffness=20.0, wall_torque=2.0, upper=0.3)
    assert true_stiffness(walled, +1, 0.0, true_range_of_motion(walled, +1, 8.0)) > 20.0
