"""What the console computes: the same library calls and the same validation as the command line.

Request models (pydantic) bound every input; a value beyond a bound is refused
with a 422 naming the field; a job that would be too long for the console
(:data:`LIMITS`) is refused with a 413 before anything runs. Results are
JSON-able dicts in human units with unit-suffixed keys, downsampled for plots.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

from rehabkit.app.jobs import Job
from rehabkit.app.limits import limits
from rehabkit.errors import InvalidParameterError, LimitExceededError

__all__ = [
    "LIMITS",
    "TooLongError",
    "TherapyRequest",
    "GeometryRequest",
    "SingularityRequest",
    "ForwardKinematicsRequest",
    "BipedRequest",
    "validate_therapy",
    "prepare_therapy",
    "run_therapy",
    "therapy_outcome",
    "therapy_result",
    "singularity",
    "forward_kinematics",
    "prepare_biped",
    "run_biped",
]

#: The console's limits on one job (the library itself allows more).
LIMITS = {"session_s": 600.0, "biped_cycles": 10.0, "biped_duration_s": 60.0, "grid": 201, "plot_points": 1500,
          "frames": 150}  # fmt: skip


class TooLongError(LimitExceededError):
    """A job longer than the console accepts (HTTP 413)."""


class _Model(BaseModel):
    """A request: unknown fields refused; no coercion (``true`` is not 1, ``"5"`` not 5); no NaN or infinity."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _refused(exc: Exception) -> ValueError:
    """A library refusal as the ValueError pydantic turns into a 422 (the library's message names the quantity)."""
    return ValueError(str(exc))


def _exact_mode(value):
    """1 or 2 as a JSON integer: ``true`` and ``1.0`` equal 1 in Python and a Literal would take them."""
    if type(value) is not int:
        raise ValueError(f"the operating mode must be the integer 1 or 2, got {value!r}")
    return value


#: The operating mode of a request (strictly the integer 1 or 2).
Mode = Annotated[Literal[1, 2], BeforeValidator(_exact_mode)]


def _floats(key: str):
    return Annotated[float, Field(**limits(key))]


class TherapyRequest(_Model):
    """The inputs of the thesis's LabVIEW console (ankle thesis, Fig. 5.21).

    Mode, movement, angles, duration, repetitions, speed. After the schema, the request builds the library's
    :class:`~rehabkit.trajectories.therapy.TherapyProgramme` and parses the fault with
    :func:`~rehabkit.sim.safety.parse_fault`: what they refuse is a 422 naming the field. The checks that need the
    mechanism (range of motion, reachability, the motor, a fault within the session) are :func:`prepare_therapy`'s.
    """

    geometry: Literal["prototype", "table-4.1"] = "prototype"
    mode: Mode = 1
    movement: Literal["flexion-extension", "abduction-adduction", "inversion-eversion"] = "flexion-extension"
    positive_deg: float = Field(30.0, **limits("amplitude_deg"))
    negative_deg: float = Field(20.0, **limits("amplitude_deg"))
    repetitions: int = Field(3, **limits("repetitions"))
    rate_rep_per_min: float = Field(5.0, **limits("rate_rep_per_min"))
    pause_s: float = Field(0.0, **limits("pause_s"))
    duration_s: float | None = Field(None, **limits("session_duration_s"))
    plant: Literal["model", "mujoco"] = "model"
    ignore_motor_limits: bool = False
    allow_beyond_range: bool = False
    inject_fault: str | None = Field(None, description="KIND@SECONDS, e.g. encoder-dropout@2.5",
                                     **limits("fault_chars"))  # fmt: skip
    simulated_patient: Literal["normal", "stiff", "spastic"] | None = Field(
        None, description="A simulated patient on the platform (offline only): its torque loads the plant instead of "
        "the thesis's passive moment, and the results compare the robot's sensorless estimate of it with the truth")

    therapy_mode: Literal["passive", "assistive", "resistive", "active"] = Field(
        "passive", description="How the robot moves the patient (rehabkit.control.admittance): the programme, assist "
        "as needed, a spring the patient pushes against, or the patient moving freely within the programme's range")
    stiffness_nm_per_rad: float | None = Field(None, gt=0.0, le=2000.0,
                                               description="The resistive mode's spring, set for the patient")

    @field_validator("inject_fault")
    @classmethod
    def _fault(cls, v):
        if v is not None:
            from rehabkit.sim.safety import parse_fault

            try:
                fault = parse_fault(v)
            except InvalidParameterError as exc:
                raise _refused(exc) from None
            if not (math.isfinite(fault.time) and fault.time >= 0.0):
                raise ValueError(f"fault time must be a finite number of seconds >= 0, got {fault.time:g} s")
        return v

    @model_validator(mode="after")
    def _library(self):
        try:
            self.programme()
        except InvalidParameterError as exc:  # out of the library's domain: refused with the request (422)
            raise _refused(exc) from None
        except LimitExceededError:  # consistent but beyond a limit: prepare_therapy's 400/413, as on the CLI
            pass
        return self

    def programme(self):
        from rehabkit.trajectories.therapy import Movement, TherapyProgramme

        return TherapyProgramme(
            mode=self.mode,
            movements=(Movement(self.movement, math.radians(self.positive_deg), math.radians(self.negative_deg)),),
            repetitions=self.repetitions,
            rate=self.rate_rep_per_min,
            pause=self.pause_s,
            duration=self.duration_s,
            name="console",
            therapy=self.therapy_mode,
            stiffness=self.stiffness_nm_per_rad,
        )

    def faults(self) -> tuple:
        """The injected fault as the library's :class:`~rehabkit.sim.safety.Fault` (none: an empty tuple)."""
        from rehabkit.sim.safety import parse_fault

        return (parse_fault(self.inject_fault),) if self.inject_fault else ()


class GeometryRequest(_Model):
    """An ankle geometry in millimetres (thesis Table 4.1 notation).

    After the schema, the request builds the library's :class:`~rehabkit.mechanisms.ankle.geometry.AnkleGeometry`:
    a geometry the library refuses (out of its bounds, no home pose, a rod too short) is a 422 naming the length.
    """

    b_mm: float = Field(**limits("length_mm"))
    c_mm: float = Field(**limits("length_mm"))
    d1_mm: float = Field(**limits("length_mm"))
    d2_mm: float = Field(**limits("length_mm"))
    e12_mm: float = Field(**limits("length_mm"))
    e13_mm: float = Field(**limits("length_mm"))
    e23_mm: float = Field(**limits("length_mm"))

    @model_validator(mode="after")
    def _library(self):
        try:
            self.geometry()
        except InvalidParameterError as exc:
            raise _refused(exc) from None
        except ArithmeticError as exc:  # the library's checks overflowed (a library bug): still the request's fault
            raise ValueError(f"the library cannot compute this geometry ({type(exc).__name__}: {exc})") from None
        return self

    def geometry(self):
        from rehabkit.mechanisms.ankle.geometry import AnkleGeometry

        return AnkleGeometry(b=self.b_mm * 1e-3, c=self.c_mm * 1e-3, d1=self.d1_mm * 1e-3, d2=self.d2_mm * 1e-3,
                             e12=self.e12_mm * 1e-3, e13=self.e13_mm * 1e-3, e23=self.e23_mm * 1e-3,
                             name="edited")  # fmt: skip

    @classmethod
    def of(cls, name: str) -> GeometryRequest:
        from rehabkit.mechanisms.ankle.geometry import load_ankle

        g = load_ankle(name)
        return cls(**{f"{k}_mm": getattr(g, k) * 1e3 for k in ("b", "c", "d1", "d2", "e12", "e13", "e23")})


class SingularityRequest(_Model):
    geometry: GeometryRequest
    mode: Mode = 1
    grid: int = Field(81, **limits("grid"))


class ForwardKinematicsRequest(_Model):
    geometry: GeometryRequest
    mode: Mode = 1
    q1_mm: float = Field(**limits("slider_mm"))
    q2_mm: float = Field(**limits("slider_mm"))


class BipedRequest(_Model):
    """A biped run. After the schema the request builds the library's
    :class:`~rehabkit.mechanisms.biped.simulation.BipedGains`; the model (a person or P-A), its joint limits against
    the set-points and the console's length limits are :func:`prepare_biped`'s (400/413 before the job)."""

    experiment: Literal["position", "gait"] = "gait"
    law: Literal["4.3", "2.79"] = "4.3"
    cycles: float = Field(1.0, **limits("biped_cycles"))
    duration_s: float = Field(8.0, **limits("biped_duration_s"))
    set_points_deg: list[_floats("set_point_deg")] = Field(default_factory=lambda: [90.0, 0.0, 20.0, -15.0, -90.0,
                                                                                      -25.0])  # fmt: skip
    kp: list[_floats("kp")] | None = None
    kv: list[_floats("kv")] | None = None
    height_m: float | None = Field(None, **limits("height_m"))
    mass_kg: float | None = Field(None, **limits("mass_kg"))
    sex: Literal["male", "female"] = "male"
    plant: Literal["model", "mujoco"] = "model"

    @field_validator("set_points_deg", "kp", "kv")
    @classmethod
    def _six(cls, v):
        if v is not None and len(v) != 6:
            raise ValueError(f"six values are needed (right hip, knee, ankle, left hip, knee, ankle), got {len(v)}")
        return v

    @model_validator(mode="after")
    def _library(self):
        if (self.height_m is None) != (self.mass_kg is None):
            raise ValueError("a person needs both height_m and mass_kg")
        try:
            self.gains()
        except InvalidParameterError as exc:
            raise _refused(exc) from None
        return self

    def gains(self):
        """The library's :class:`~rehabkit.mechanisms.biped.simulation.BipedGains` of the request."""
        from rehabkit.mechanisms.biped.simulation import BipedGains

        defaults = BipedGains()
        return BipedGains(kp=tuple(self.kp) if self.kp else defaults.kp, kv=tuple(self.kv) if self.kv else defaults.kv,
                          law=self.law)  # fmt: skip


def _downsample(n: int, limit: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, limit)).astype(int))


def _listed(a: np.ndarray, digits: int = 6) -> list:
    """Rounded nested lists for JSON; a missing sample (NaN: an encoder that dropped out) becomes null."""
    a = np.round(np.asarray(a, dtype=float), digits)
    if np.all(np.isfinite(a)):
        return a.tolist()
    return np.where(np.isfinite(a), a, None).tolist()


# --- ankle therapy -------------------------------------------------------------------------------


def prepare_therapy(req: TherapyRequest):
    """Geometry, programme, reference and sizing of a request, validated (raises on a bad or too long one)."""
    from rehabkit.mechanisms.ankle.geometry import load_ankle
    from rehabkit.mechanisms.ankle.session import validate_session

    g = load_ankle(req.geometry)
    prog = req.programme()
    ref = prog.reference()
    length = float(ref.time[-1] + 1e-3)
    if length > LIMITS["session_s"]:
        raise TooLongError(
            f"the session lasts {length:.0f} s, more than the console's limit of {LIMITS['session_s']:.0f} s; "
            "use the command line (rehabkit ankle therapy) for longer runs"
        )
    for fault in req.faults():  # a fault after the session's end would silently never fire
        if not fault.time < length:
            raise InvalidParameterError(
                f"inject_fault time {fault.time:g} s is after the session's end (limit < {length:.3f} s)"
            )
    report = validate_session(g, prog.mode, ref, programme=prog, ignore_motor_limits=req.ignore_motor_limits,
                              allow_beyond_range=req.allow_beyond_range)  # fmt: skip
    return g, prog, ref, report


def validate_therapy(req: TherapyRequest) -> dict:
    """The CLI's validation (range of motion, reachability, travel, motor): ``{"ok", "error", "sizing"}``."""
    try:
        _, prog, ref, report = prepare_therapy(req)
    except (InvalidParameterError, LimitExceededError) as exc:
        return {"ok": False, "error": str(exc), "sizing": None}
    return {"ok": True, "error": None, "sizing": report.as_dict(), "session_s": float(ref.time[-1] + 1e-3),
            "programme_toml": prog.to_toml()}  # fmt: skip


def therapy_outcome(metrics: dict) -> dict:
    """How a session ended, for the console's headline: ``stopped``, ``text`` (:func:`outcome_line`), and for a stop
    its ``reason`` (the stop reason's label), ``explanation`` (in words), ``category`` and ``time_s`` (else None).

    Examples
    --------
    >>> o = therapy_outcome({"stopped": True, "stop_time_s": 2.0, "stop_reason": "emergency-stop",
    ...                      "stop_category": "category 1", "standstill_s": 0.07, "travel_after_halt_mm": 0.6})
    >>> o["reason"], o["category"], o["time_s"], o["explanation"]
    ('emergency-stop', 'category 1', 2.0, 'the emergency stop was pressed')
    >>> therapy_outcome({"stopped": False, "standstill_s": 0.02})["reason"] is None
    True
    """
    from rehabkit.mechanisms.ankle.session import STOP_EXPLANATIONS, outcome_line

    stopped = bool(metrics.get("stopped"))
    reason = (metrics.get("stop_reason") or "unknown") if stopped else None
    return {
        "stopped": stopped,
        "text": outcome_line(metrics),
        "reason": reason,
        "explanation": STOP_EXPLANATIONS.get(reason, reason) if stopped else None,
        "category": metrics.get("stop_category") if stopped else None,
        "time_s": metrics.get("stop_time_s") if stopped else None,
    }


def run_therapy(req: TherapyRequest, job: Job, prepared=None, *, limits=None, on_session=None) -> dict:
    """The therapy job; ``prepared`` is :func:`prepare_therapy`'s result when the caller validated already.

    ``limits``: the supervisor's limits (a patient's, :func:`~rehabkit.records.patients.supervisor_limits_for`;
    default the robot's); ``on_session``: called with the session once it ran, before the files are written (a
    patient's session is stored there).
    """
    from rehabkit.io import atomic_write_text, write_csv
    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopOptions
    from rehabkit.mechanisms.ankle.session import run_session
    from rehabkit.multibody.plants import ankle_plant
    from rehabkit.reports.ankle_session import session_columns

    job.report(0.05, "validating the programme")
    g, prog, ref, report = prepare_therapy(req) if prepared is None else prepared
    faults = req.faults()
    job.report(0.15, f"closed loop on the {req.plant} plant")
    options = ClosedLoopOptions(faults=faults) if limits is None else ClosedLoopOptions(faults=faults, limits=limits)
    if req.simulated_patient is not None:
        from dataclasses import replace

        from rehabkit.patient import load_patient

        options = replace(options, patient=load_patient(req.simulated_patient))
    session = run_session(g, prog.mode, ref, programme=prog, options=options,
                          ignore_motor_limits=req.ignore_motor_limits, allow_beyond_range=req.allow_beyond_range,
                          plant=ankle_plant(req.plant), validated=report)  # fmt: skip
    if on_session is not None:
        on_session(session)
    job.report(0.7, "writing the time series")
    write_csv(job.file("timeseries.csv"), session_columns(session))
    atomic_write_text(job.file("programme.toml"), prog.to_toml())
    job.report(0.85, "preparing the plots and the 3D view")
    out = therapy_result(session)
    job.report(0.95, "done")
    outcome = out["outcome"]
    if outcome["stopped"]:  # the job ran to its end, but the session did not (the command line's exit status 3)
        job.final_message = f"stopped: {outcome['reason']}, {outcome['category']}, at t = {outcome['time_s']:.3f} s"
    return out


def therapy_result(session) -> dict:
    """What the therapy page shows of a session (offline or live): ``metrics``, ``outcome``
    (:func:`therapy_outcome`), ``series`` (downsampled for the plots) and ``frames`` (the 3D view's)."""
    from rehabkit.mechanisms.ankle.kinematics import platform_outline, platform_points

    g, r = session.geometry, session.result
    deg = np.degrees
    idx = _downsample(r.time.size, LIMITS["plot_points"])
    series = {
        "time_s": _listed(r.time[idx], 4),
        "q_ref_mm": _listed(r.reference[idx, :2] * 1e3, 4),
        "q_encoder_mm": _listed(r.encoders[idx] * 1e3, 4),
        "psi_ref_deg": _listed(deg(r.reference[idx, 6:9]), 4),
        "psi_deg": _listed(deg(r.platform_angles[idx]), 4),
        "voltage_V": _listed(r.voltage[idx], 3),
        "load_N": _listed(r.loads[idx], 3),
    }
    if r.metrics.get("simulated_patient") is not None:  # a simulated patient: its true torque and the estimate
        from rehabkit.mechanisms.ankle.signals import Aux

        series["patient_torque_Nm"] = _listed(r.aux[idx, Aux.PATIENT_X : Aux.PATIENT_Z + 1], 3)
        estimated = r.aux[idx, Aux.PATIENT_X_ESTIMATED : Aux.PATIENT_Z_ESTIMATED + 1]
        series["patient_torque_estimated_Nm"] = _listed(estimated, 3)
    if r.metrics.get("therapy_mode", "passive") != "passive":  # an active mode: the pose the admittance commanded
        from rehabkit.mechanisms.ankle.signals import Aux

        series["psi_commanded_deg"] = _listed(deg(r.aux[idx, Aux.PSI_X_COMMANDED : Aux.PSI_Z_COMMANDED + 1]), 4)
    fidx = _downsample(r.time.size, LIMITS["frames"])
    pts = platform_points(g, r.platform_angles[fidx])  # (f, 2, 3): B1, B2
    guides = np.stack([g.guide_points(q) for q in r.state[fidx, :2]])  # (f, 2, 3): A1, A2
    plates = platform_outline(g, r.platform_angles[fidx])
    frames = {"time_s": _listed(r.time[fidx], 3), "B_m": _listed(pts), "A_m": _listed(guides),
              "plate_m": _listed(plates), "post_m": [[0.0, -g.c - 0.02, 0.0], [0.0, 0.0, 0.0]]}  # fmt: skip
    summary = session.summary()
    return {"metrics": summary, "outcome": therapy_outcome(summary), "series": series, "frames": frames}


# --- ankle design ----------------------------------------------------------------------------------


def singularity(req: SingularityRequest) -> dict:
    from rehabkit.mechanisms.ankle.singularity import singularity_map

    if req.grid > LIMITS["grid"]:
        raise TooLongError(f"grid {req.grid} x {req.grid} is beyond the console's {LIMITS['grid']} points per axis")
    smap = singularity_map(req.geometry.geometry(), req.mode, req.grid)

    def grid(a):
        return [[None if not np.isfinite(v) else round(float(v), 9) for v in row] for row in a]

    return {
        "summary": smap.summary(),
        "axis_names": list(smap.axis_names),
        "angles_1_deg": _listed(np.degrees(smap.angles_1), 4),
        "angles_2_deg": _listed(np.degrees(smap.angles_2), 4),
        "det_A_normalized": grid(smap.normalized_det_a),
        "det_B": grid(smap.det_b),
    }


def forward_kinematics(req: ForwardKinematicsRequest) -> dict:
    from rehabkit.mechanisms.ankle.fk_polynomial import solve_forward_displacement

    res = solve_forward_displacement(req.geometry.geometry(), req.mode, np.array([req.q1_mm, req.q2_mm]) * 1e-3)
    working = res.working_mode()
    return {
        "solutions": len(res.solutions),
        "assembly_modes": [
            {"B1_mm": _listed(a.points[0] * 1e3, 4), "B2_mm": _listed(a.points[1] * 1e3, 4),
             "angles_deg": _listed(np.degrees(a.angles), 4), "working": a is working}
            for a in res.assembly_modes
        ],
    }  # fmt: skip


# --- biped ---------------------------------------------------------------------------------------------


def prepare_biped(req: BipedRequest):
    """The model of a biped request, after the console's limits (raises on a too long run or a bad person)."""
    from rehabkit.mechanisms.biped.model import check_joint_angles, load_biped

    if req.experiment == "gait" and req.cycles > LIMITS["biped_cycles"]:
        raise TooLongError(f"{req.cycles:g} gait cycles are more than the console's {LIMITS['biped_cycles']:g}")
    if req.experiment == "position" and req.duration_s > LIMITS["biped_duration_s"]:
        raise TooLongError(f"{req.duration_s:g} s is longer than the console's {LIMITS['biped_duration_s']:g} s")
    if (req.height_m is None) != (req.mass_kg is None):
        raise InvalidParameterError("a person needs both a height and a mass")
    if req.height_m is not None:
        from rehabkit.mechanisms.biped.anthropometry import model_from_person

        model = model_from_person(req.height_m, req.mass_kg, req.sex)
    else:
        model = load_biped()
    if req.experiment == "position":  # the command line's check: each set-point within its joint's limits
        check_joint_angles(model, np.radians(req.set_points_deg))
    return model


def run_biped(req: BipedRequest, job: Job, model=None) -> dict:
    """The biped job; ``model`` is :func:`prepare_biped`'s result when the caller validated already."""
    from rehabkit.io import write_csv
    from rehabkit.mechanisms.biped.kinematics import joint_positions
    from rehabkit.mechanisms.biped.simulation import JOINT_KEYS, gait_experiment, position_experiment
    from rehabkit.multibody.plants import biped_plant
    from rehabkit.reports.biped_run import biped_columns

    job.report(0.05, "building the model")
    model = prepare_biped(req) if model is None else model
    gains = req.gains()
    job.report(0.15, f"closed loop on the {req.plant} plant")
    plant = biped_plant(req.plant)
    if req.experiment == "position":
        run = position_experiment(model, tuple(req.set_points_deg), req.duration_s, gains=gains, plant=plant)
    else:
        run = gait_experiment(model, req.cycles, gains=gains, plant=plant)
    job.report(0.75, "writing the time series")
    deg = np.degrees
    names = JOINT_KEYS
    write_csv(job.file("timeseries.csv"), biped_columns(run))
    idx = _downsample(run.time.size, LIMITS["plot_points"])
    fidx = _downsample(run.time.size, LIMITS["frames"])
    joints = joint_positions(model, run.q[fidx])[..., 1:]  # (f, leg, 4 points, (forward, up))
    desired = joint_positions(model, run.reference[fidx, :6])[..., 1:]
    job.report(0.95, "done")
    return {
        "metrics": run.metrics,
        "model": model.name,
        "series": {
            "time_s": _listed(run.time[idx], 4),
            "q_deg": _listed(deg(run.q[idx]), 4),
            "q_ref_deg": _listed(deg(run.reference[idx, :6]), 4),
            "error_deg": _listed(deg(run.error[idx]), 4),
            "torque_Nm": _listed(run.torque[idx], 4),
            "joints": list(names),
        },  # fmt: skip
        "frames": {
            "time_s": _listed(run.time[fidx], 3),
            "legs_m": _listed(joints, 5),
            "desired_m": _listed(desired, 5),
        },  # fmt: skip
    }
