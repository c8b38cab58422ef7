"""Every numeric limit of the console's request models, in one place, in the units of the requests.

The request models (:mod:`rehabkit.app.services`, :mod:`rehabkit.app.shoulder_services`) take their pydantic
``Field`` limits from :data:`FIELD_LIMITS` only, so that the schema (``/openapi.json``) shows them and a value beyond
one is refused with 422 before anything runs. They are a first, cheap filter: each model then builds the library's own
parameter objects (``AnkleGeometry``, ``TherapyProgramme``, ``BipedGains``, ``LoadCase``, ``parse_fault``) in a
``model_validator``, so whatever the library refuses the console refuses too, with the library's message (one source
of truth). Where the library publishes a :class:`rehabkit.core.bounds.Bound`, the entry here is meant to be derived
from it (``BOUND.scaled(1e3, "mm").field_limits()``); the comment beside each entry names the library's check.
"""

from __future__ import annotations

__all__ = ["FIELD_LIMITS", "MAX_BODY_BYTES", "MAX_ECHO_CHARS", "limits"]

#: The largest request body the console reads (a larger one is refused with 413 before it is parsed).
MAX_BODY_BYTES = 1 << 20

#: An input echoed in an error message is cut to this many characters.
MAX_ECHO_CHARS = 100

FIELD_LIMITS: dict[str, dict[str, float]] = {
    # ankle geometry (mm): AnkleGeometry's lengths b, c, d1, d2, e12, e13, e23 (mechanisms/ankle/geometry.py,
    # _positive_length today; its length Bound when published: LENGTH_BOUNDS.scaled(1e3, "mm").field_limits())
    "length_mm": {"gt": 0.0, "le": 2000.0},
    # slider positions of forward kinematics (mm): the actuator travel (the lead screw's stroke bound)
    "slider_mm": {"ge": -1000.0, "le": 1000.0},
    # therapy amplitudes (deg): Movement's amplitude check (trajectories/therapy.py, in [0, 90) deg)
    "amplitude_deg": {"ge": 0.0, "le": 90.0},
    # TherapyProgramme.repetitions (the library allows 1..10000; the console's session limit is tighter)
    "repetitions": {"ge": 1, "le": 500},
    # TherapyProgramme.rate (repetitions per minute, (0, 60])
    "rate_rep_per_min": {"gt": 0.0, "le": 60.0},
    # TherapyProgramme.pause (s, library [0, 3600])
    "pause_s": {"ge": 0.0, "le": 600.0},
    # TherapyProgramme.duration (s; the library's MAX_SESSION_S, the console's LIMITS["session_s"] is tighter)
    "session_duration_s": {"gt": 0.0, "le": 3600.0},
    # a fault, KIND@SECONDS (sim/safety.py parse_fault); the length only: the kind and time are parse_fault's
    "fault_chars": {"max_length": 40},
    # ankle singularity grid points per axis (the console's LIMITS["grid"] gives 413 above 201)
    "grid": {"ge": 11, "le": 1000},
    # biped gait cycles: the command line's [1/6000, 50] (at least two control periods; gait_experiment's range)
    "biped_cycles": {"ge": 1.0 / 6000.0, "le": 50.0},
    # biped position experiment (s): the command line's [0.002, 600] (position_experiment's range)
    "biped_duration_s": {"ge": 0.002, "le": 600.0},
    # biped set-points (deg): the command line's +-180 deg; the model's joint limits (check_joint_angles) then apply
    "set_point_deg": {"ge": -180.0, "le": 180.0},
    # BipedGains kp (N m/rad) and kv (N m s/rad): >= 0 in the library; upper limits the command line's MAX_KP, MAX_KV
    "kp": {"ge": 0.0, "le": 1e5},
    "kv": {"ge": 0.0, "le": 1e4},
    # a person (anthropometry.model_from_person checks the table's range: these are only a coarse filter)
    "height_m": {"gt": 0.0, "le": 3.0},
    "mass_kg": {"gt": 0.0, "le": 500.0},
    # shoulder synthesis
    "seed": {"ge": 0, "le": 2**31 - 1},
    "n_starts": {"ge": 1, "le": 4000},
    # shoulder analysis: joint angles (deg) and the load (statics.LoadCase: finite and >= 0)
    "shoulder_angle_deg": {"ge": -360.0, "le": 360.0},
    "load_mass_kg": {"gt": 0.0, "le": 1000.0},
    "lever_m": {"gt": 0.0, "le": 10.0},
}


def limits(key: str) -> dict[str, float]:
    """The ``Field`` keywords of the limit ``key`` of :data:`FIELD_LIMITS` (a copy)."""
    return dict(FIELD_LIMITS[key])
