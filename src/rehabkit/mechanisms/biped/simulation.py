"""Closed-loop simulation of the fixed-hip biped: PD + gravity compensation at a fixed rate.

The experiments of biped thesis chapter 5 on the equations model (M, C, g of
:mod:`rehabkit.mechanisms.biped.dynamics`), run by the same fixed-rate
zero-order-hold loop as the ankle robot (:func:`rehabkit.sim.loop.run_fixed_rate`):

* the **sensor** reads the joint angles and rates;
* the **controller** is PD + gravity compensation (:mod:`rehabkit.control.pd`),
  law (4.3) or (2.79), gains Table 4.4; with ``motors="actuated"`` it sends
  each motor the voltage ``v = R_a tau / (r K_a)`` (option M2 of spec §4.3),
  clamped to the motor's supply;
* the **supervisor** stops the run when the state stops being finite or a
  joint goes beyond its anatomical limit by more than a margin;
* the **plant** is ``(M(q) + D_J) q'' + C q' + g + D_B q' = tau`` integrated by
  classical Runge-Kutta (the thesis's block model used RK4, §4.5) over each
  control period with the command held. ``D_J = diag(r^2 J_m)`` and
  ``D_B = diag(r^2 B)`` are the motors' reflected inertia and damping with
  ``motors="actuated"``, zero otherwise (the thesis's equations model, where
  the motors' signals are computed afterwards from the motion, option M1).

Experiment 1 (position control, §5.2.1): from the hanging pose q = 0, the
right leg to flexion (hip 90°, knee 0°, ankle 20°), the left to extension
(hip -15°, knee -90°, ankle -25°). Experiment 2 (motion control, §5.2.2):
the gait references of :mod:`rehabkit.trajectories.gait`, 12-s cycles, left
leg half a cycle behind, starting on the reference (angles and rates).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.actuators.catalog import CROUZET_82_830_502, CROUZET_82_850_002, MOTENERGY_ME1003
from rehabkit.actuators.gearbox import GearedJoint, MotorSignals
from rehabkit.control.pd import TABLE_4_4, PDLaw
from rehabkit.core.lazy import lazy_import
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.biped.model import JOINT_NAMES, BipedModel, check_joint_angles, load_biped
from rehabkit.sim.loop import Component, NoWork, make_loop
from rehabkit.sim.record import Record, SignalNames
from rehabkit.sim.safety import StopReason
from rehabkit.trajectories.gait import gait_reference

_kernels = lazy_import("rehabkit.mechanisms.biped._loop_kernels")

__all__ = [
    "BipedGains",
    "JointReference",
    "BipedPlant",
    "BipedPlantStart",
    "BipedPlantBuild",
    "ModelPlant",
    "BipedPlantParams",
    "BipedPlantWork",
    "DynamicsWork",
    "PDParams",
    "PDWork",
    "JointLimitParams",
    "BIPED_SIGNALS",
    "default_motors",
    "BipedRun",
    "simulate",
    "position_experiment",
    "gait_experiment",
    "POSITION_SET_POINTS_DEG",
    "settling_times",
    "JOINT_KEYS",
]

#: The joints as metric keys: right_hip, right_knee, ... left_ankle.
JOINT_KEYS = tuple(n.replace(" ", "_") for n in JOINT_NAMES)

#: Experiment 1 set-points (deg): right leg to flexion, left leg to extension (thesis §5.2.1, Table 5.2).
POSITION_SET_POINTS_DEG = (90.0, 0.0, 20.0, -15.0, -90.0, -25.0)

#: Gear ratios (hip, knee, ankle): not in the thesis; the placeholders of spec biped §4.3.
DEFAULT_GEAR_RATIOS = (10.0, 50.0, 20.0)


def default_motors(ratios: tuple[float, float, float] = DEFAULT_GEAR_RATIOS) -> tuple[GearedJoint, ...]:
    """The thesis's motors (§4.3.3) on the six joints: ME1003 hips, 82 830 502 knees, 82 850 002 ankles."""
    motors = (MOTENERGY_ME1003, CROUZET_82_830_502, CROUZET_82_850_002)
    return tuple(GearedJoint(m, r) for m, r in zip(motors * 2, tuple(ratios) * 2))


@dataclass(frozen=True)
class BipedGains:
    """PD gains per joint (N m/rad, N m s/rad), the law, and the control period (s). Default: Table 4.4, (4.3)."""

    kp: tuple[float, ...] = tuple(TABLE_4_4["kp"])
    kv: tuple[float, ...] = tuple(TABLE_4_4["kv"])
    law: PDLaw = PDLaw.VELOCITY_DAMPING
    period: float = 1e-3

    def __post_init__(self) -> None:
        object.__setattr__(self, "law", PDLaw.parse(self.law))
        for key in ("kp", "kv"):
            v = np.asarray(getattr(self, key), dtype=float)
            if v.shape != (6,) or not np.all(np.isfinite(v)) or np.any(v < 0):
                shown = ", ".join(f"{x:g}" for x in np.ravel(v))
                raise InvalidParameterError(f"gain {key} must be six finite values >= 0, got ({shown})")
            object.__setattr__(self, key, tuple(float(x) for x in v))
        if not (math.isfinite(self.period) and 0 < self.period <= 0.01):
            raise InvalidParameterError(f"control period must be in (0, 10 ms], got {self.period!r} s")


# --- component types -------------------------------------------------------------------------


class DynamicsWork(NamedTuple):
    """Scratch of the equations model: M(q) (6, 6), C(q, q') q' (6,), g(q) (6,)."""

    M: NDArray
    h: NDArray
    g: NDArray


class BipedPlantParams(NamedTuple):
    """The equations plant ``(M(q) + D_J) q'' + C q' + g + D_B q' = input_gain * u``, RK4 per period."""

    theta: NDArray  # (2, 9) lumped parameters per leg
    extra_inertia: NDArray  # (6,) the motors' reflected inertia r^2 J_m (actuated), else 0
    extra_damping: NDArray  # (6,) their reflected damping r^2 B, else 0
    input_gain: NDArray  # (6,) N m per unit of command (1 for torques, r K_a / R_a per volt)
    substeps: int  # RK4 steps per control period


class BipedPlantWork(NamedTuple):
    dyn: DynamicsWork
    tau: NDArray  # (6,) joint torques of the held command
    stages: NDArray  # (4, 12) RK4 stages
    scratch: NDArray  # (12,)


class PDParams(NamedTuple):
    """PD + gravity compensation per joint (Table 4.4) and the command it sends."""

    kp: NDArray
    kv: NDArray
    law: int  # PDLaw
    theta: NDArray  # lumped parameters, for g(q)
    out_gain: NDArray  # command per N m (1 for torques, 1 / torque_per_volt for volts)
    u_limit: NDArray  # the command's limit per joint (inf for torques, the motor's supply voltage)


class PDWork(NamedTuple):
    g: NDArray
    tau: NDArray


class JointLimitParams(NamedTuple):
    lower: NDArray  # (6,) rad, the anatomical limits widened by the margin
    upper: NDArray


class BipedPlantStart(NamedTuple):
    """What :func:`simulate` tells its plant factory."""

    model: BipedModel
    dt: float
    x0: NDArray  # (12,) (q, q') at the start
    substeps: int
    extra_inertia: NDArray
    extra_damping: NDArray
    input_gain: NDArray


@dataclass
class BipedPlantBuild:
    """A plant ready for the biped's loop: its name, loop kernel, component and what must stay alive."""

    name: str
    kernel: object
    component: Component
    keepalive: tuple = ()


class BipedPlant(Protocol):
    """What :func:`simulate` is handed as its plant (:class:`ModelPlant`, or
    :class:`rehabkit.multibody.biped.MujocoBipedPlant`)."""

    name: str

    def build(self, start: BipedPlantStart) -> BipedPlantBuild: ...


class ModelPlant:
    """The equations model (M, C, g of :mod:`rehabkit.mechanisms.biped.dynamics`), RK4 in the loop."""

    name = "model"

    def build(self, start: BipedPlantStart) -> BipedPlantBuild:
        params = BipedPlantParams(np.ascontiguousarray(start.model.lumped_parameters), start.extra_inertia,
                                  start.extra_damping, start.input_gain, int(start.substeps))  # fmt: skip
        work = BipedPlantWork(_dynamics_work(), np.zeros(6), np.zeros((4, 12)), np.zeros(12))
        return BipedPlantBuild(self.name, _kernels.advance_biped, Component(params, work))


def _dynamics_work() -> DynamicsWork:
    return DynamicsWork(np.zeros((6, 6)), np.zeros(6), np.zeros(6))


#: The column names of the biped loop's record: joint angles (rad) and rates, their readings, the commands,
#: the plant's status, and the references.
BIPED_SIGNALS = SignalNames(
    state=JOINT_KEYS + tuple(f"{j}_rate" for j in JOINT_KEYS),
    measured=tuple(f"{j}_measured" for j in JOINT_KEYS) + tuple(f"{j}_rate_measured" for j in JOINT_KEYS),
    command=tuple(f"{j}_command" for j in JOINT_KEYS),
    aux=("plant_status",),
    reference=tuple(f"{j}_ref" for j in JOINT_KEYS) + tuple(f"{j}_rate_ref" for j in JOINT_KEYS)
    + tuple(f"{j}_accel_ref" for j in JOINT_KEYS),
)


# --- running ----------------------------------------------------------------------------------


class JointReference(NamedTuple):
    """Joint references sampled at the control period: time (n,) and q_d, q_d', q_d'' (n, 6), SI."""

    time: NDArray
    q: NDArray
    qd: NDArray
    qdd: NDArray


@dataclass
class BipedRun:
    """A recorded run (SI; columns by name in :attr:`record`) and its metrics (human units, unit-suffixed keys)."""

    model: BipedModel
    record: Record
    torque: NDArray  # (n, 6): the controller's joint torque (N m)
    motors: tuple[GearedJoint, ...]
    motor_mode: str
    experiment: str = "custom"
    plant: str = "model"
    metrics: dict = field(default_factory=dict)

    @property
    def time(self) -> NDArray:
        return self.record.time

    @property
    def reference(self) -> NDArray:
        """(n, 18): q_d, q_d', q_d''."""
        return self.record.reference

    @property
    def state(self) -> NDArray:
        """(n, 12): q, q'."""
        return self.record.state

    @property
    def command(self) -> NDArray:
        """(n, 6): joint torque (N m), or motor voltage (V) with actuated motors."""
        return self.record.command

    @property
    def stop_reason(self) -> StopReason:
        return self.record.stop_reason

    @property
    def stop_time(self) -> float | None:
        return self.record.stop_time

    @property
    def q(self) -> NDArray:
        return self.state[:, :6]

    @property
    def qd(self) -> NDArray:
        return self.state[:, 6:]

    @property
    def error(self) -> NDArray:
        """``q_d - q`` (rad), as the thesis plots it."""
        return self.reference[:, :6] - self.q

    def accelerations(self) -> NDArray:
        """q'' (n, 6) of the plant at each recorded tick under that tick's command (for the motor signals)."""
        m = self.model
        extra_j, extra_b, gain = _motor_terms(self.motors, self.motor_mode)
        out = np.zeros((self.time.size, 12))
        _kernels.accelerations_batch(self.state, self.command * gain, m.lumped_parameters, extra_j, extra_b,
                                     _dynamics_work(), out)  # fmt: skip
        return out[:, 6:]

    def motor_signals(self) -> list[MotorSignals]:
        """Per joint: voltage, current, motor torque and speed, electrical and mechanical power (option M1/M2)."""
        with np.errstate(over="ignore", invalid="ignore"):
            return self._motor_signals()

    def _motor_signals(self) -> list[MotorSignals]:
        qdd = self.accelerations()
        if self.motor_mode == "actuated":  # the motor's own equation (B.42) with the voltage the controller sent
            out = []
            for j, gj in enumerate(self.motors):
                mot, r = gj.motor, gj.ratio
                v = self.command[:, j]
                i = (v - mot.back_emf_constant * r * self.qd[:, j]) / mot.resistance
                tm = mot.torque_constant * i
                w = r * self.qd[:, j]
                out.append(MotorSignals(voltage=v, current=i, motor_torque=tm, motor_speed=w,
                                        electrical_power=v * i, mechanical_power=tm * w))  # fmt: skip
            return out
        return [gj.signals(self.qd[:, j], qdd[:, j], self.torque[:, j]) for j, gj in enumerate(self.motors)]


def _motor_terms(motors, motor_mode):
    if motor_mode == "actuated":
        return (np.array([m.reflected_inertia for m in motors]), np.array([m.reflected_damping for m in motors]),
                np.array([m.torque_per_volt for m in motors]))  # fmt: skip
    return np.zeros(6), np.zeros(6), np.ones(6)


def simulate(
    model: BipedModel,
    reference: JointReference,
    *,
    q0: ArrayLike | None = None,
    qd0: ArrayLike | None = None,
    gains: BipedGains | None = None,
    motors: tuple[GearedJoint, ...] | None = None,
    motor_mode: Literal["post", "actuated"] = "post",
    limit_margin_deg: float = 5.0,
    substeps: int = 2,
    experiment: str = "custom",
    plant: BipedPlant | None = None,
) -> BipedRun:
    """Run the closed loop over the joint ``reference`` (sampled at the control period).

    Parameters
    ----------
    model : BipedModel
    reference : JointReference
        Time and ``(q_d, q_d', q_d'')``, each (n, 6), rad.
    q0, qd0 : array_like, optional
        The start (default: the reference's first sample, at rest).
    gains : BipedGains, optional
        PD gains, law and period (default Table 4.4, law (4.3), 1 ms).
    motors : tuple of GearedJoint, optional
        One geared motor per joint (default :func:`default_motors`).
    motor_mode : {"post", "actuated"}
        ``"post"`` simulates the equations model and computes the motor signals from the motion
        (option M1); ``"actuated"`` puts the motors in the loop (option M2, voltage-limited).
    limit_margin_deg : float
        How far beyond its anatomical limit a joint may go before the supervisor stops the run.
    substeps : int
        RK4 steps per control period.
    experiment : str
        A label kept with the run.
    plant : BipedPlant, optional
        :class:`ModelPlant` (the equations model, default) or
        :class:`rehabkit.multibody.biped.MujocoBipedPlant` (MuJoCo's RK4 at the same step).

    Returns
    -------
    BipedRun

    Raises
    ------
    InvalidParameterError
        On a bad option, a time grid not at the control period, or non-finite references;
        ``LimitExceededError`` for references beyond the joint limits.
    """
    gains = BipedGains() if gains is None else gains
    motors = default_motors() if motors is None else tuple(motors)
    plant = ModelPlant() if plant is None else plant
    if len(motors) != 6:
        raise InvalidParameterError(f"six geared motors are needed (one per joint), got {len(motors)}")
    if motor_mode not in ("post", "actuated"):
        raise InvalidParameterError(f"motor_mode must be 'post' or 'actuated', got {motor_mode!r}")
    if not (isinstance(substeps, int) and 1 <= substeps <= 100):
        raise InvalidParameterError(f"substeps must be an integer in [1, 100], got {substeps!r}")
    if not (math.isfinite(limit_margin_deg) and limit_margin_deg >= 0):
        raise InvalidParameterError(f"joint-limit margin must be finite and >= 0 deg, got {limit_margin_deg!r}")
    t = np.asarray(reference.time, dtype=float)
    dt = gains.period
    if t.ndim != 1 or t.size < 2 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise InvalidParameterError(f"time must be a grid with the control period {dt} s")
    ref = np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float).reshape(t.size, 6)
                                               for a in (reference.q, reference.qd, reference.qdd)], axis=1))  # fmt: skip
    if not np.all(np.isfinite(ref)):
        raise InvalidParameterError("the references must be finite")
    check_joint_angles(model, ref[:, :6])
    x = np.zeros(12)
    x[:6] = ref[0, :6] if q0 is None else check_joint_angles(model, q0)
    if qd0 is not None:
        x[6:] = np.asarray(qd0, dtype=float)
    theta = np.ascontiguousarray(model.lumped_parameters)
    extra_j, extra_b, gain = _motor_terms(motors, motor_mode)
    if motor_mode == "actuated":
        out_gain, u_limit = 1.0 / gain, np.array([m.motor.voltage_limit for m in motors])
    else:
        out_gain, u_limit = np.ones(6), np.full(6, np.inf)
    margin = math.radians(limit_margin_deg)
    built = plant.build(BipedPlantStart(model, dt, x.copy(), int(substeps), extra_j, extra_b, gain))
    controller = Component(PDParams(np.array(gains.kp), np.array(gains.kv), int(gains.law), theta, out_gain, u_limit),
                           PDWork(np.zeros(6), np.zeros(6)))  # fmt: skip
    supervisor = Component(JointLimitParams(model.limits.lower - margin, model.limits.upper + margin), NoWork())
    loop = make_loop(built.kernel, ref, dt, plant=built.component, sensor=Component(NoWork(), NoWork()),
                     controller=controller, supervisor=supervisor, x0=x, aux0=np.zeros(1), names=BIPED_SIGNALS,
                     ramp_ticks=1, time=t, keepalive=built.keepalive)  # fmt: skip
    record = loop.run()
    command = record.command
    run = BipedRun(
        model=model, record=record, torque=command * gain if motor_mode == "actuated" else command.copy(),
        motors=motors, motor_mode=motor_mode, experiment=experiment, plant=built.name,
    )  # fmt: skip
    del loop, built  # the run is over: MuJoCo's model and data may go
    run.metrics = run_metrics(run)
    return run


def settling_times(time: NDArray, q: NDArray, target: NDArray, start: NDArray, band_deg: float = 0.5,
                   fraction: float = 0.02) -> NDArray:  # fmt: skip
    """Time after which each joint stays within ``max(fraction |step|, band)`` of its target (s; NaN if never).

    The band of spec biped §12.1 (the thesis gives no criterion, §12.2 item 30).
    """
    band = np.maximum(fraction * np.abs(target - start), math.radians(band_deg))
    outside = np.abs(q - target) > band
    out = np.full(q.shape[1], np.nan)
    for j in range(q.shape[1]):
        idx = np.flatnonzero(outside[:, j])
        if idx.size == 0:
            out[j] = time[0]
        elif idx[-1] < time.size - 1:
            out[j] = time[idx[-1] + 1]
    return out - time[0]


def _finite_only(value, found: list):
    """``value`` with every non-finite number replaced by None (noted in ``found``)."""
    if isinstance(value, dict):
        return {k: _finite_only(v, found) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_only(v, found) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        found.append(True)
        return None
    return value


def _checked(metrics: dict) -> dict:
    """A run that diverged (the supervisor stopped it) may leave overflowing numbers: they become null, and
    ``diverged`` says so, rather than NaN in a report."""
    found: list = []
    out = _finite_only(metrics, found)
    out["diverged"] = bool(found) or bool(metrics.get("diverged", False))
    return out


def run_metrics(run: BipedRun) -> dict:
    """Per-joint metrics in degrees, seconds, N m, V, A (keys carry their unit)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _checked(_run_metrics(run))


def _run_metrics(run: BipedRun) -> dict:
    err = np.degrees(run.error)
    names = JOINT_KEYS
    out: dict = {
        "experiment": run.experiment,
        "duration_s": float(run.time[-1] - run.time[0] + (run.time[1] - run.time[0])) if run.time.size > 1 else 0.0,
        "stopped": run.stop_reason is not StopReason.NONE,
        "stop_reason": None if run.stop_reason is StopReason.NONE else run.stop_reason.label,
        "stop_time_s": run.stop_time,
        "motors": run.motor_mode,
        "plant": run.plant,
        "max_abs_error_deg": dict(zip(names, np.max(np.abs(err), axis=0).tolist())),
        "final_error_deg": dict(zip(names, err[-1].tolist())),
        "peak_torque_Nm": dict(zip(names, np.max(np.abs(run.torque), axis=0).tolist())),
    }
    signals = run.motor_signals()
    out["peak_motor_voltage_V"] = dict(zip(names, [float(np.max(np.abs(s.voltage))) for s in signals]))
    out["peak_motor_current_A"] = dict(zip(names, [float(np.max(np.abs(s.current))) for s in signals]))
    out["motor_limit_violations"] = [f"{n}: {v}" for n, gj, s in zip(names, run.motors, signals)
                                     for v in gj.violations(s)]  # fmt: skip
    return out


def position_experiment(
    model: BipedModel | None = None,
    set_points_deg=POSITION_SET_POINTS_DEG,
    duration: float = 8.0,
    **kwargs,
) -> BipedRun:
    """Experiment 1 (thesis §5.2.1): from the hanging pose, constant set-points (deg), ``duration`` s."""
    model = load_biped() if model is None else model
    gains = kwargs.get("gains") or BipedGains()
    target = np.radians(np.asarray(set_points_deg, dtype=float))
    if target.shape != (6,):
        raise InvalidParameterError(f"six set-points are needed, got {set_points_deg!r}")
    check_joint_angles(model, target)
    if not (math.isfinite(duration) and 0 < duration <= 600):
        raise InvalidParameterError(f"duration must be in (0, 600] s, got {duration!r}")
    t = np.arange(0.0, duration, gains.period)
    q_ref = np.broadcast_to(target, (t.size, 6))
    zeros = np.zeros((t.size, 6))
    run = simulate(model, JointReference(t, q_ref, zeros, zeros), q0=np.zeros(6), experiment="position", **kwargs)
    settle = settling_times(run.time, run.q, target, np.zeros(6))
    names = JOINT_KEYS
    run.metrics["settling_time_s"] = dict(zip(names, [None if math.isnan(s) else float(s) for s in settle]))
    with np.errstate(over="ignore", invalid="ignore"):
        overshoot = np.degrees(np.max(np.sign(target - 0.0)[None, :] * (run.q - target), axis=0))
    run.metrics["overshoot_deg"] = dict(zip(names, np.maximum(overshoot, 0.0).tolist()))
    run.metrics["initial_torque_Nm"] = dict(zip(names, run.torque[0].tolist()))
    run.metrics = _checked(run.metrics)
    return run


def gait_experiment(model: BipedModel | None = None, cycles: float = 2.0, **kwargs) -> BipedRun:
    """Experiment 2 (thesis §5.2.2): ``cycles`` 12-s gait cycles starting on the reference (pose and rates:
    the left leg starts at 50 %, between two of the ankle's via points, where its reference moves).

    ``max_abs_error_deg`` covers the whole run; ``last_cycle_max_abs_error_deg`` the last full cycle.
    """
    model = load_biped() if model is None else model
    gains = kwargs.get("gains") or BipedGains()
    if not (math.isfinite(cycles) and 0 < cycles <= 50):
        raise InvalidParameterError(f"number of gait cycles must be in (0, 50], got {cycles!r}")
    t = np.arange(0.0, 12.0 * cycles, gains.period)
    q, qd, qdd = gait_reference(t)
    run = simulate(model, JointReference(t, q, qd, qdd), qd0=qd[0], experiment="gait", **kwargs)
    names = JOINT_KEYS
    last = run.time >= max(0.0, run.time[-1] - 12.0 + 1e-9)
    with np.errstate(over="ignore", invalid="ignore"):
        err = np.degrees(np.abs(run.error[last]))
        run.metrics["last_cycle_max_abs_error_deg"] = dict(zip(names, err.max(axis=0).tolist()))
        run.metrics["last_cycle_rms_error_deg"] = dict(zip(names, np.sqrt(np.mean(err**2, axis=0)).tolist()))
    run.metrics = _checked(run.metrics)
    return run
