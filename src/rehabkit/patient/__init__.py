"""Simulated patients: the passive moment of the ankle, voluntary effort, spasticity and tremor.

:mod:`rehabkit.patient.model` holds the model, its TOML files and its readable torque; the plants apply it
(:mod:`rehabkit.mechanisms.ankle.plant`, :mod:`rehabkit.multibody.ankle`) through the compiled
:mod:`rehabkit.patient._kernels`. :mod:`rehabkit.patient.truth` gives the true values an assessment should find.
"""

from rehabkit.patient.model import (
    AXES,
    BUILTIN_PATIENTS,
    Effort,
    PassiveJoint,
    PatientModel,
    PatientParams,
    Spasticity,
    Tremor,
    load_patient,
    no_patient_params,
    passive_elastic_torque,
    patient_from_mapping,
    patient_from_toml,
    patient_params,
    patient_toml,
    patient_torque,
)

__all__ = [
    "AXES",
    "BUILTIN_PATIENTS",
    "Effort",
    "PassiveJoint",
    "PatientModel",
    "PatientParams",
    "Spasticity",
    "Tremor",
    "load_patient",
    "no_patient_params",
    "passive_elastic_torque",
    "patient_from_mapping",
    "patient_from_toml",
    "patient_params",
    "patient_toml",
    "patient_torque",
]
