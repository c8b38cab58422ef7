"""A therapy session end to end: validate the programme, run the closed loop, save what it recorded.

Validation happens before anything runs (thesis §11.3, spec §11.3): the
amplitudes against the range of motion, the reference against the workspace
(every pose reachable), the carriage travel, and the motor's speed, torque and
voltage (:mod:`rehabkit.mechanisms.ankle.sizing`). A violation raises
:class:`rehabkit.errors.LimitExceededError` naming the limit; the motor checks
can be waived explicitly (``ignore_motor_limits``), the travel cannot.
"""

from __future__ import annotations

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
) -> Session:
    """Validate, then simulate the closed loop over ``reference``."""
    report = validate_session(geometry, mode, reference, programme, actuator, ignore_motor_limits, allow_beyond_range)
    result = run_closed_loop(
        geometry, mode, reference.time, reference.angles, reference.rates, reference.accels,
        actuator=actuator, gains=gains, limits=limits, faults=faults,
    )  # fmt: skip
    return Session(mode=mode, reference=reference, sizing=report, result=result, programme=programme)


def save_session(session: Session, out_dir: str | Path, title: str = "Ankle therapy session") -> dict[str, str]:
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
    files["csv"] = str(write_csv(out / "timeseries.csv", cols))
    figs = plot_closed_loop(r, out)
    for f in figs:
        files[f.stem] = str(f)
    if session.programme is not None:
        from rehabkit.sim.record import atomic_write_text

        files["programme"] = str(atomic_write_text(out / "programme.toml", session.programme.to_toml()))
    notes = []
    if not session.sizing.ok:
        notes.append("Beyond the motor: " + "; ".join(session.sizing.violations))
    if r.stop_reason.value:
        notes.append(f"The supervisor stopped the run at {r.stop_time:.3f} s: {r.stop_reason.label}.")
    summary = {k: v for k, v in session.summary().items() if not isinstance(v, list)}
    files["report"] = str(write_html_report(out / "report.html", title, summary, figs, notes))
    return files
