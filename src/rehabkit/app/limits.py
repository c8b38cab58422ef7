"""Every numeric limit of the console's request models, in one place, in the units of the requests.

The request models (:mod:`rehabkit.app.services`, :mod:`rehabkit.app.shoulder_services`) take their pydantic
``Field`` limits from :data:`FIELD_LIMITS` only, so that the schema (``/openapi.json``) shows them and a value beyond
one is refused with 422 before anything runs. They are a first, cheap filter: each model then builds the library's own
parameter objects (``AnkleGeometry``, ``TherapyProgramme``, ``BipedGains``, ``LoadCase``, ``parse_fault``) in a
``model_validator``, so whatever the library refuses the console refuses too, with the library's message (one source
of truth). Where the library publishes a :class:`rehabkit.core.bounds.Bound`, the entry here is derived from it
(scaled to the request's unit, and lowered where the console runs only short jobs); the comment beside each entry
names the check.
"""

from __future__ import annotations

import math
from dataclasses import replace

from rehabkit.core.bounds import Bound
from rehabkit.mechanisms.ankle.geometry import LENGTH_BOUNDS, SLIDER_BOUND
from rehabkit.mechanisms.biped.simulation import RUN_BOUNDS
from rehabkit.trajectories.therapy import PROGRAMME_BOUNDS

__all__ = ["FIELD_LIMITS", "MAX_BODY_BYTES", "MAX_ECHO_CHARS", "limits"]

#: The largest request body the console reads (a larger one is refused with 413 before it is parsed).
MAX_BODY_BYTES = 1 << 20

#: An input echoed in an error message is cut to this many characters.
MAX_ECHO_CHARS = 100

DEG = 180.0 / math.pi


def _field(
    bound: Bound, factor: float = 1.0, *, lower: float | None = None, upper: float | None = None
) -> dict[str, float]:
    """``bound`` in the request's unit (``factor`` from SI), its lower limit raised to ``lower`` and its upper limit
    lowered to ``upper`` where the console is tighter than the library (a job the console runs must be short; the
    command line allows the library's range). A limit the console sets is closed."""
    scaled = bound.scaled(factor, bound.unit)
    if lower is not None and lower > scaled.lower:
        scaled = replace(scaled, lower=lower, open_lower=False)
    if upper is not None and upper < scaled.upper:
        scaled = replace(scaled, upper=upper, open_upper=False)
    return scaled.field_limits()


assert len({(b.lower, b.upper) for b in LENGTH_BOUNDS.values()}) == 1, "the console gives every length one bound"

FIELD_LIMITS: dict[str, dict[str, float]] = {
    # ankle geometry (mm): AnkleGeometry's lengths b, c, d1, d2, e12, e13, e23 (LENGTH_BOUNDS); the triangle and the
    # rods' reach at home are AnkleGeometry's own checks, run by the request model
    "length_mm": _field(LENGTH_BOUNDS["b"], 1e3),
    # slider positions of forward kinematics (mm): the library's SLIDER_BOUND, the console's +-1000 mm (the travel of
    # any ankle geometry within the length bounds)
    "slider_mm": _field(SLIDER_BOUND, 1e3, lower=-1000.0, upper=1000.0),
    # therapy amplitudes (deg): PROGRAMME_BOUNDS["amplitude"], [0, 90) deg
    "amplitude_deg": _field(PROGRAMME_BOUNDS["amplitude"], DEG),
    # TherapyProgramme.repetitions: the library's [1, 10000], at most 500 at the console (its session limit)
    "repetitions": _field(PROGRAMME_BOUNDS["repetitions"], upper=500),
    # TherapyProgramme.rate (repetitions per minute, (0, 60])
    "rate_rep_per_min": _field(PROGRAMME_BOUNDS["rate"]),
    # TherapyProgramme.pause: the library's [0, 3600] s, at most 600 s at the console
    "pause_s": _field(PROGRAMME_BOUNDS["pause"], upper=600.0),
    # TherapyProgramme.duration: the library's (0, 7200] s, at most 3600 s at the console
    "session_duration_s": _field(PROGRAMME_BOUNDS["duration"], upper=3600.0),
    # a fault, KIND@SECONDS (sim/safety.py parse_fault); the length only: the kind and time are parse_fault's
    "fault_chars": {"max_length": 40},
    # ankle singularity grid points per axis (the console's LIMITS["grid"] gives 413 above 201)
    "grid": {"ge": 11, "le": 1000},
    # biped gait cycles: RUN_BOUNDS["cycles"] (at least two control periods; gait_experiment's range)
    "biped_cycles": _field(RUN_BOUNDS["cycles"]),
    # biped position experiment (s): RUN_BOUNDS["duration"]
    "biped_duration_s": _field(RUN_BOUNDS["duration"]),
    # biped set-points (deg): RUN_BOUNDS["set_point"], +-180 deg; the model's joint limits then apply
    "set_point_deg": _field(RUN_BOUNDS["set_point"], DEG),
    # BipedGains kp (N m/rad) and kv (N m s/rad): RUN_BOUNDS
    "kp": _field(RUN_BOUNDS["kp"]),
    "kv": _field(RUN_BOUNDS["kv"]),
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
