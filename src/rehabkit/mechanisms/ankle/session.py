"""A therapy session end to end: validate the programme, run the closed loop, save what it recorded.

Validation happens before anything runs (thesis §11.3, spec §11.3): the
amplitudes against the range of motion, the reference against the workspace
(every pose reachable), the carriage travel, and the motor's speed, torque and
voltage (:mod:`rehabkit.mechanisms.ankle.sizing`). A violation raises
:class:`rehabkit.errors.LimitExceededError` naming the limit; the motor checks
can be waived explicitly (``ignore_motor_limits``), the travel cannot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.errors import LimitExceededError
from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopResult, ControllerGains, SupervisorLimits, run_closed_loop
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_locked_pose, check_mode, check_pose
from rehabkit.mechanisms.ankle.sizing import SizingReport, size_actuators
from rehabkit.sim.record import write_csv, write_html_report
from rehabkit.sim.safety import Fault
from rehabkit.trajectories.therapy import AngleReference, TherapyProgramme

__all__ = ["Session", "validate_session", "run_session", "save_session"]


@dataclass
class Session:
    mode: object
    reference: AngleReference
    sizing: SizingReport
    result: ClosedLoopResult | None = None
    programme: TherapyProgramme | None = None
    geometry: AnkleGeometry | None = None

    def summary(self) -> dict:
        out = dict(self.result.metrics) if self.result is not None else {}
        out["motor_limits_ok"] = self.sizing.ok
        out["motor_limit_violations"] = self.sizing.violations
        return out


def validate_session(
    geometry: AnkleGeometry,
    mode,
    reference: AngleReference,
    programme: TherapyProgramme | None = None,
    actuator: ScrewActuator | None = None,
    ignore_motor_limits: bool = False,
    allow_beyond_range: bool = False,
) -> SizingReport:
    """Check everything before a run; returns the sizing report (raises on a violation)."""
    m = check_mode(geometry, mode)
    if m is OperatingMode.MODE_2:  # sessions run the robot as built: psi_y locked (thesis §5.4, D21)
        check_locked_pose(m, reference.angles)
    if programme is not None:
        programme.check_range_of_motion(geometry, allow_beyond_range)
    check_pose(geometry, m, reference.angles, allow_beyond_range)  # the reference itself
    report = size_actuators(geometry, m, reference, actuator)
    travel = [v for v in report.violations if "travel" in v]
    if travel:
        raise LimitExceededError(f"the programme leaves the actuator travel: {travel[0]}")
    if report.violations and not ignore_motor_limits:
        raise LimitExceededError(
            f"the programme is beyond the motor: {report.violations[0]} (and {len(report.violations) - 1} more); "
            "slow it down or pass ignore_motor_limits (--ignore-motor-limits)"
        )
    return report


def run_session(
    geometry: AnkleGeometry,
    mode,
    reference: AngleReference,
    programme: TherapyProgramme | None = None,
    actuator: ScrewActuator | None = None,
    gains: ControllerGains | None = None,
    limits: SupervisorLimits | None = None,
    faults: tuple[Fault, ...] = (),
    ignore_motor_limits: bool = False,
    allow_beyond_range: bool = False,
    plant: str = "model",
) -> Session:
    """Validate, then simulate the closed loop over ``reference`` on ``plant`` ("model" or "mujoco")."""
    report = validate_session(geometry, mode, reference, programme, actuator, ignore_motor_limits, allow_beyond_range)
    result = run_closed_loop(
        geometry, mode, reference.time, reference.angles, reference.rates, reference.accels,
        actuator=actuator, gains=gains, limits=limits, faults=faults, plant=plant,
    )  # fmt: skip
    return Session(mode=mode, reference=reference, sizing=report, result=result, programme=programme,
                   geometry=geometry)  # fmt: skip


def save_session(session: Session, out_dir: str | Path, title: str = "Ankle therapy session",
                 extra_notes: tuple[str, ...] = ()) -> dict[str, str]:  # fmt: skip
    """Time series (CSV), plots (PNG), the programme (TOML) and an HTML report into ``out_dir``."""
    from rehabkit.viz.therapy import plot_closed_loop

    out = Path(out_dir)
    r = session.result
    files = {}
    deg = np.degrees
    cols = {"time_s": r.time}
    for j in (0, 1):
        cols[f"q{j + 1}_ref_mm"] = r.reference[:, j] * 1e3
        cols[f"q{j + 1}_encoder_mm"] = r.measured[:, j] * 1e3
        cols[f"q{j + 1}_true_mm"] = r.state[:, j] * 1e3
        cols[f"q{j + 1}_dot_mm_s"] = r.state[:, 2 + j] * 1e3
        cols[f"u{j + 1}_V"] = r.voltage[:, j]
        cols[f"load{j + 1}_N"] = r.loads[:, j]
    for k, name in enumerate(("psi_x", "psi_y", "psi_z")):
        cols[f"{name}_ref_deg"] = deg(r.reference[:, 6 + k])
        cols[f"{name}_true_deg"] = deg(r.platform_angles[:, k])
        cols[f"{name}_fk_deg"] = deg(r.estimated_angles[:, k])
    cols["sensor_status"] = r.status
    if r.plant == "mujoco":
        cols["loop_closure_error_m"] = r.constraint_violation
    files["csv"] = str(write_csv(out / "timeseries.csv", cols))
    figs = plot_closed_loop(r, out)
    for f in figs:
        files[f.stem] = str(f)
    renderer = None
    if r.plant == "mujoco":
        from rehabkit.multibody.render import ankle_frames

        frames, renderer = ankle_frames(r, session.geometry, session.mode, out / "multibody_frames.png")
        figs.append(frames)
        files["multibody_frames"] = str(frames)
    if session.programme is not None:
        from rehabkit.sim.record import atomic_write_text

        files["programme"] = str(atomic_write_text(out / "programme.toml", session.programme.to_toml()))
    notes = []
    if not session.sizing.ok:
        notes.append("Beyond the motor: " + "; ".join(session.sizing.violations))
    if r.stop_reason.value:
        notes.append(f"The supervisor stopped the run at {r.stop_time:.3f} s: {r.stop_reason.label}.")
    if r.plant == "mujoco":
        notes.append(f"Plant: the MuJoCo multibody model (frames drawn by {renderer}); largest loop-closure error "
                     f"{r.metrics['max_constraint_violation_m']:.2e} m.")  # fmt: skip
    notes.extend(extra_notes)
    summary = {k: v for k, v in session.summary().items() if not isinstance(v, list)}
    files["report"] = str(write_html_report(out / "report.html", title, summary, figs, notes))
    return files


def fastest_feasible_profile(
    geometry: AnkleGeometry,
    name: str,
    actuator: ScrewActuator | None = None,
    dt: float = 1e-3,
    max_scale: float = 50.0,
) -> tuple[float, OperatingMode, AngleReference, SizingReport]:
    """The fastest playback of the thesis profile ``name`` that the motor can follow.

    Returns ``(time_scale, mode, reference, sizing)`` with the smallest ``time_scale`` >= 1 (to 1 %) at
    which :func:`rehabkit.mechanisms.ankle.sizing.size_actuators` finds no violated motor limit (speed,
    torque, voltage): the same angles, played ``time_scale`` times slower. Raises
    :class:`~rehabkit.errors.LimitExceededError` if even ``max_scale`` is too fast.
    """
    from rehabkit.trajectories.therapy import named_profile

    def sized(scale):
        mode, ref = named_profile(name, dt, scale)
        return mode, ref, size_actuators(geometry, mode, ref, actuator)

    mode, ref, report = sized(1.0)
    if report.ok:
        return 1.0, mode, ref, report
    if not sized(max_scale)[2].ok:
        raise LimitExceededError(f"profile {name!r} is beyond the motor even {max_scale:g} times slower")
    lo, hi = 1.0, max_scale
    while hi / lo > 1.01:
        mid = math.sqrt(lo * hi)
        if sized(mid)[2].ok:
            hi = mid
        else:
            lo = mid
    scale = math.ceil(hi * 100.0) / 100.0
    mode, ref, report = sized(scale)
    return scale, mode, ref, report
