"""Closed-loop simulation of the ankle robot: encoders, backstepping + ESO per actuator, supervisor.

The control structure of thesis Ch. 6 (spec §10): platform angle references
go through the inverse kinematics to slider references ``(q*, q*', q*'')``;
each actuator is controlled independently by backstepping (6.23) with the
extended state observer (6.27) estimating its velocity and the lumped
disturbance; encoders quantise the slider positions at 150 counts/mm; a
supervisor stops the run with a voltage ramp-down when something is wrong.
The loop is :func:`rehabkit.sim.loop.run_fixed_rate`; the plant is
:mod:`rehabkit.mechanisms.ankle.plant`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from rehabkit.actuators.dc_motor import ScrewActuator, encoder_counts_per_metre
from rehabkit.control.backstepping import backstepping_voltage, saturate
from rehabkit.control.observers import discretize_eso, eso_step
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_locked_pose, check_mode
from rehabkit.mechanisms.ankle.kinematics import locked_slider_motion, slider_motion
from rehabkit.mechanisms.ankle.plant import (
    AUX_SIZE,
    cog_coordinates,
    det_a_of_pose,
    locked_plant_start,
    locked_plant_step,
    plant_output,
    plant_step,
    pose_history,
    track_pose,
    zoh_coefficients,
)
from rehabkit.mechanisms.ankle.statics import (
    GRAVITY,
    PASSIVE_TORQUE_COEFFICIENTS,
    PROTOTYPE_MASSES,
    AnkleMassModel,
)
from rehabkit.sim.loop import run_fixed_rate
from rehabkit.sim.metrics import max_abs, rms, time_at_limit
from rehabkit.sim.safety import Fault, FaultKind, StopReason

__all__ = [
    "ControllerGains",
    "SupervisorLimits",
    "ClosedLoopResult",
    "LoopSetup",
    "build_closed_loop",
    "run_closed_loop",
    "result_from_record",
]

SPIKE_SIZE = 0.05  # m: the absurd jump of a "sensor-spike" fault


@dataclass(frozen=True)
class ControllerGains:
    """Backstepping and observer gains (Table 6.1) and the control period."""

    k1: float = 600.0
    k2: float = 580.0
    zeta: float = 1.0
    omega_n: float = 40.0
    period: float = 1e-3

    def __post_init__(self) -> None:
        for key in ("k1", "k2", "zeta", "omega_n", "period"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise InvalidParameterError(f"controller {key} must be positive and finite, got {v!r}")
        if self.period > 0.05:
            raise InvalidParameterError(f"control period {self.period} s is longer than the 50 ms limit")


@dataclass(frozen=True)
class SupervisorLimits:
    """When the supervisor stops a run (SI).

    ``det_a`` is the near-singularity limit: of |det A| / (e13 e23 c) in mode 1, of the transmission
    |dq/dpsi_z| relative to home in mode 2 with psi_y locked; 0 disables that check.
    """

    tracking_error: float = 5e-3
    saturation_time: float = 0.5
    det_a: float = 1e-2
    sensor_jump: float = 5e-3
    ramp_time: float = 0.2

    def __post_init__(self) -> None:
        for key in ("tracking_error", "saturation_time", "sensor_jump", "ramp_time"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise InvalidParameterError(f"supervisor limit {key} must be positive and finite, got {v!r}")
        if not (math.isfinite(self.det_a) and 0 <= self.det_a < 1):
            raise InvalidParameterError(f"supervisor det_a limit must be in [0, 1), got {self.det_a}")


@njit(cache=True, _nrt=False)
def encoder_sensor(t, x, params, y):
    """Quantised slider positions; a dropped encoder reads NaN (status 1)."""
    counts, dropout_time, spike_time, spike_size, dt = params
    status = 0
    for j in range(2):
        if t >= dropout_time[j]:
            y[j] = np.nan
            status = 1
        else:
            y[j] = np.round(x[j] * counts) / counts
            if abs(t - spike_time[j]) < 0.5 * dt:
                y[j] += spike_size
    return status


@njit(cache=True, inline="always")
def _start_observers(z, started, y, ref):
    """At the first valid reading: each observer at the measured position and the reference rate, no disturbance."""
    if started[0] == 0.0:
        for j in range(2):
            z[j, 0] = y[j]
            z[j, 1] = ref[2 + j]
            z[j, 2] = 0.0
            z[j, 3] = 0.0
        started[0] = 1.0


@njit(cache=True, _nrt=False)
def backstepping_eso_controller(t, y, ref, params, state, u):
    """Per-actuator backstepping (6.23) with the ESO (6.27); the command is clamped to +-vmax.

    ``ref`` = (q1*, q2*, q1*', q2*', q1*'', q2*'', ...); ``state`` = (z (2, 4), started (1,)).
    A missing reading (NaN) leaves the command and the observers as they were.
    """
    ad, bd, k1, k2, gain, vmax = params[:6]
    z, started = state
    if math.isnan(y[0]) or math.isnan(y[1]):
        return
    _start_observers(z, started, y, ref)
    for j in range(2):
        v = backstepping_voltage(y[j], z[j, 1], z[j, 2], ref[j], ref[2 + j], ref[4 + j], k1, k2, gain)
        u[j] = saturate(v, vmax)
        eso_step(z[j], ad, bd, y[j], u[j])


@njit(cache=True, _nrt=False)
def locked_backstepping_eso_controller(t, y, ref, params, state, u):
    """Mode 2 with psi_y locked: the per-actuator law of :func:`backstepping_eso_controller`, with the
    commands projected onto the mechanism's one motion.

    The two actuators drive one DOF; a command component ``w`` with ``w . dq/dpsi_z = 0`` moves
    nothing and only presses the actuators against each other through the lock. The projection
    ``u <- s (s . u) / |s|^2`` (s = dq/dpsi_z at the sensor's estimate, ``params[6][3:5]``) removes it
    before saturation (which scales both commands, keeping their direction) and before the
    observers see the command. ``params[7]`` = 0.0 disables the projection (the thesis's
    independent control, for comparison).
    """
    ad, bd, k1, k2, gain, vmax, est, project = params
    z, started = state
    if math.isnan(y[0]) or math.isnan(y[1]):
        return
    _start_observers(z, started, y, ref)
    for j in range(2):
        u[j] = backstepping_voltage(y[j], z[j, 1], z[j, 2], ref[j], ref[2 + j], ref[4 + j], k1, k2, gain)
    if project != 0.0:
        s0, s1 = est[3], est[4]
        along = (s0 * u[0] + s1 * u[1]) / (s0 * s0 + s1 * s1)
        u[0] = along * s0
        u[1] = along * s1
    peak = max(abs(u[0]), abs(u[1]))
    if peak > vmax:
        for j in range(2):
            u[j] = saturate(u[j] * (vmax / peak), vmax)
    for j in range(2):
        eso_step(z[j], ad, bd, y[j], u[j])


@njit(cache=True, inline="always")
def _signal_checks(y, status, u, ref, params, prev, sat_time, started):
    """The checks of the readings and the command, common to both plants; 0 or a stop reason."""
    err_limit, vmax, sat_limit, _, jump_limit, dt = params[:6]
    if status != 0 or math.isnan(y[0]) or math.isnan(y[1]):
        return 4
    if started[0] != 0.0 and max(abs(y[0] - prev[0]), abs(y[1] - prev[1])) > jump_limit:
        return 5
    started[0] = 1.0
    prev[0] = y[0]
    prev[1] = y[1]
    if max(abs(y[0] - ref[0]), abs(y[1] - ref[1])) > err_limit:
        return 1
    if abs(u[0]) >= vmax * (1.0 - 1e-12) or abs(u[1]) >= vmax * (1.0 - 1e-12):
        sat_time[0] += dt
    else:
        sat_time[0] = 0.0
    if sat_time[0] >= sat_limit:
        return 2
    return 0


@njit(cache=True, _nrt=False)
def ankle_supervisor(t, y, status, u, ref, aux, params, state):
    """Stop reasons (see :class:`rehabkit.sim.safety.StopReason`); writes the estimated pose to aux[7:11]."""
    det_limit, geo, det_scale = params[3], params[6], params[7]
    home, guide_x, c, rods, k1, k2, mode = geo
    prev, sat_time, seed, pts, psi, xi, started = state
    reason = _signal_checks(y, status, u, ref, params, prev, sat_time, started)
    if reason != 0:
        return reason
    if track_pose(home, guide_x, c, rods, k1, k2, y, seed, psi, pts) < 0:
        return 6
    for i in range(3):
        aux[7 + i] = psi[i]
    det = det_a_of_pose(pts, y, guide_x, c, rods, mode) / det_scale
    aux[10] = det
    if abs(det) < det_limit:
        return 3
    return 0


@njit(cache=True, _nrt=False)
def locked_encoder_sensor(t, x, params, y):
    """Mode 2 with psi_y locked: both encoders, projected onto the one-DOF mechanism.

    The quantised readings of :func:`encoder_sensor` give psi_z by least squares (Gauss-Newton on
    ``q_i(psi_z) = y_i``, seeded by extrapolating the last two estimates), and the readings become
    ``q_i(psi_z)``. Without the projection the two per-actuator controllers see quantisation errors
    that no motion of the rigid mechanism can remove (at home both sliders read the same offset while
    psi_z moves them oppositely), and their observers wind the actuators up against each other.
    Status: 0 valid, 1 a reading missing, 2 readings that no psi_z explains to within the limit
    (the encoders disagree about the rigid mechanism), 3 no psi_z found. ``params[6]`` (5,) holds
    (previous, last psi_z estimate, |dq/dpsi_z|, dq1/dpsi_z, dq2/dpsi_z there), shared with
    :func:`locked_supervisor` and :func:`locked_backstepping_eso_controller`.
    """
    status = encoder_sensor(t, x, params[:5], y)
    if status != 0:
        return status
    geo, est, d, qs, limit = params[5:10]
    home, guide_x, c, rods = geo[0], geo[1], geo[2], geo[3]
    th = est[1] if math.isnan(est[0]) else 2.0 * est[1] - est[0]
    converged = False
    r0 = r1 = ss = 0.0
    for _ in range(30):
        if not locked_slider_motion(home, guide_x, c, rods, th, d, qs):
            return 3
        r0, r1 = qs[0] - y[0], qs[1] - y[1]
        ss = qs[2] * qs[2] + qs[3] * qs[3]
        step = (qs[2] * r0 + qs[3] * r1) / ss
        th -= step
        if abs(step) < 1e-13:
            converged = True
            break
    if not converged:
        return 3
    if max(abs(r0), abs(r1)) > limit:
        return 2
    est[0] = est[1]
    est[1] = th
    est[2] = math.sqrt(ss)
    est[3] = qs[2]
    est[4] = qs[3]
    y[0] = qs[0] - (qs[2] * step)  # q_i at the final estimate, to first order in the last (tiny) step
    y[1] = qs[1] - (qs[3] * step)
    return 0


@njit(cache=True, _nrt=False)
def locked_supervisor(t, y, status, u, ref, aux, params, state):
    """The supervisor of mode 2 with psi_y locked, on the readings of :func:`locked_encoder_sensor`.

    The common checks, then: sensor status 2 (encoders that disagree about the rigid mechanism) is
    absurd, 3 unsolvable; the transmission |dq/dpsi_z| relative to home below the ``det_a`` limit is
    near a singularity. Writes (0, 0, psi_z) and the transmission to aux[7:11].
    """
    trans_limit, trans_scale = params[3], params[7]
    prev, sat_time, est, started = state
    if status == 2:
        return 5
    if status == 3:
        return 6
    reason = _signal_checks(y, status, u, ref, params, prev, sat_time, started)
    if reason != 0:
        return reason
    aux[7] = 0.0
    aux[8] = 0.0
    aux[9] = est[1]
    aux[10] = est[2] / trans_scale
    if aux[10] < trans_limit:
        return 3
    return 0


@dataclass
class ClosedLoopResult:
    """Everything a run recorded, in SI, and its metrics (human units, unit-suffixed keys)."""

    time: NDArray
    reference: NDArray  # (n, 9): q*, q*', q*'' (2 each), desired angles (3)
    state: NDArray  # (n, 4): q1, q2, q1', q2'
    measured: NDArray  # (n, 2)
    voltage: NDArray  # (n, 2)
    aux: NDArray  # (n, AUX_SIZE), see rehabkit.mechanisms.ankle.plant
    status: NDArray
    stop_reason: StopReason
    stop_time: float | None
    metrics: dict = field(default_factory=dict)
    plant: str = "model"

    @property
    def platform_angles(self) -> NDArray:
        return self.aux[:, 0:3]

    @property
    def estimated_angles(self) -> NDArray:
        return self.aux[:, 7:10]

    @property
    def loads(self) -> NDArray:
        return self.aux[:, 3:5]

    @property
    def constraint_violation(self) -> NDArray:
        """Loop-closure error of the plant (m): 0 for the analytic model, MuJoCo's for the multibody plant."""
        return self.aux[:, 11]


def locked_transmission_scale(geometry: AnkleGeometry) -> float:
    """|dq/dpsi_z| (m/rad) at the home pose of mode 2 with psi_y locked: the unit of its transmission ratio."""
    qs = np.zeros(6)
    locked_slider_motion(geometry.home_points, geometry.guide_x, geometry.c, geometry.rod_lengths, 0.0,
                         np.zeros((6, 3)), qs)  # fmt: skip
    return float(math.hypot(qs[2], qs[3]))


def _references(geometry, mode, time, angles, rates, accels):
    """Slider references (q*, q*', q*'') and the platform references, one row per tick (n, 9)."""
    a = np.asarray(angles, dtype=float)
    return np.ascontiguousarray(np.concatenate([slider_motion(geometry, mode, a, rates, accels), a], axis=1))


def build_closed_loop(
    geometry: AnkleGeometry,
    mode,
    time: NDArray,
    angles: NDArray,
    rates: NDArray,
    accels: NDArray,
    actuator: ScrewActuator | None = None,
    gains: ControllerGains | None = None,
    limits: SupervisorLimits | None = None,
    masses: AnkleMassModel = PROTOTYPE_MASSES,
    passive_torque: bool = True,
    quantize: bool = True,
    faults: tuple[Fault, ...] = (),
    coordinate_locked: bool = True,
    plant: str = "model",
) -> LoopSetup:
    """Everything :func:`run_closed_loop` hands to the compiled loop (references, components, records).

    ``plant``: ``"model"`` (the compiled actuator + platform model of :mod:`rehabkit.mechanisms.ankle.plant`)
    or ``"mujoco"`` (the multibody model of :mod:`rehabkit.multibody.ankle`, with rods, carriages and
    platform inertia and the loops closed by constraints).
    """
    if plant not in ("model", "mujoco"):
        raise InvalidParameterError(f"plant must be 'model' or 'mujoco', got {plant!r}")
    m = check_mode(geometry, mode)
    act = ScrewActuator() if actuator is None else actuator
    gains = ControllerGains() if gains is None else gains
    limits = SupervisorLimits() if limits is None else limits
    t = np.asarray(time, dtype=float)
    dt = gains.period
    if t.ndim != 1 or t.size < 2 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise InvalidParameterError(f"time must be a grid with the control period {dt} s")
    ref = _references(geometry, m, t, angles, rates, accels)
    n = t.size
    k1, k2 = m.active_axes
    scale = geometry.e13 * geometry.e23 * geometry.c
    gravity = GRAVITY.copy()
    g5 = cog_coordinates(geometry.home_points, masses.platform_cog)
    plant_params = (
        geometry.home_points, geometry.guide_x, geometry.c, geometry.rod_lengths, k1, k2, int(m),
        np.array(PASSIVE_TORQUE_COEFFICIENTS), 1.0 if passive_torque else 0.0, g5,
        masses.platform_mass, gravity, np.stack([zoh_coefficients(act.alpha / act.j_eq, dt)] * 2),
        np.full(2, act.input_gain),
        np.full(2, act.p / act.j_eq), np.full(2, np.inf), scale,
    )  # fmt: skip
    stall = np.full(2, np.inf)
    dropout = np.full(2, np.inf)
    spike = np.full(2, np.inf)
    for f in faults:
        {FaultKind.ACTUATOR_STALL: stall, FaultKind.ENCODER_DROPOUT: dropout, FaultKind.SENSOR_SPIKE: spike}[f.kind][
            f.channel
        ] = f.time
    plant_params = plant_params[:15] + (stall, scale)
    x = np.zeros(4)
    x[:2] = ref[0, :2]
    aux = np.zeros(AUX_SIZE)
    if m is OperatingMode.MODE_2:  # the built robot: psi_y locked, one DOF (D21)
        check_locked_pose(m, ref[:, 6:9])
        scale = locked_transmission_scale(geometry)
        step_fn = locked_plant_step
        plant_params = (
            geometry.home_points, geometry.guide_x, geometry.c, geometry.rod_lengths, masses.platform_cog,
            masses.platform_mass, gravity, np.full(2, act.input_gain), np.full(2, act.p / act.j_eq),
            np.full(2, act.alpha / act.j_eq), stall, scale,
        )  # fmt: skip
        plant_work = (np.array([ref[0, 8], 0.0]), np.zeros((6, 3)), np.zeros(6), np.zeros(2))
        locked_plant_start(x, plant_params, plant_work, aux)
    else:
        step_fn = plant_step
        plant_work = (pose_history(ref[0, 6:9]), np.zeros((2, 3)), np.zeros(3), np.zeros(2))
        plant_output(x, plant_params, plant_work, aux)
    multibody = None
    if plant == "mujoco":
        from rehabkit.multibody.ankle import build_ankle, mujoco_plant_args, set_ankle_pose

        multibody = build_ankle(geometry, m, masses=masses, actuator=act)
        set_ankle_pose(multibody, ref[0, 6:9])
        # the same start: the exact assembly at the first pose, at rest (x and aux of the analytic plant above)
        step_fn, plant_params, plant_work = mujoco_plant_args(multibody, stall, passive_torque, scale, dt)
    counts = encoder_counts_per_metre(act) if quantize else 1e15
    sensor_params = (counts, dropout, spike, SPIKE_SIZE, dt)
    ad, bd = discretize_eso(gains.zeta, gains.omega_n, act.input_gain, dt)
    ctrl_params = (ad, bd, gains.k1, gains.k2, act.input_gain, act.voltage_limit)
    ctrl_state = (np.zeros((2, 4)), np.zeros(1))
    geo = (geometry.home_points, geometry.guide_x, geometry.c, geometry.rod_lengths, k1, k2, int(m))
    sup_params = (limits.tracking_error, act.voltage_limit, limits.saturation_time, limits.det_a,
                  limits.sensor_jump, dt, geo, scale)  # fmt: skip
    sensor, controller = encoder_sensor, backstepping_eso_controller
    if m is OperatingMode.MODE_2:
        qs0 = np.zeros(6)
        locked_slider_motion(geometry.home_points, geometry.guide_x, geometry.c, geometry.rod_lengths, ref[0, 8],
                             np.zeros((6, 3)), qs0)  # fmt: skip
        estimate = np.array([np.nan, ref[0, 8], math.hypot(qs0[2], qs0[3]), qs0[2], qs0[3]])
        controller = locked_backstepping_eso_controller
        ctrl_params = ctrl_params + (estimate, 1.0 if coordinate_locked else 0.0)
        sensor = locked_encoder_sensor
        sensor_params = sensor_params + (geo, estimate, np.zeros((6, 3)), np.zeros(6), limits.sensor_jump)
        supervisor = locked_supervisor
        sup_state = (np.zeros(2), np.zeros(1), estimate, np.zeros(1))
    else:
        supervisor = ankle_supervisor
        sup_state = (np.zeros(2), np.zeros(1), pose_history(ref[0, 6:9]), np.zeros((2, 3)), np.zeros(3),
                     np.zeros(2), np.zeros(1))  # fmt: skip
    rec_x, rec_y, rec_u = np.zeros((n, 4)), np.zeros((n, 2)), np.zeros((n, 2))
    rec_aux, rec_status = np.zeros((n, AUX_SIZE)), np.zeros(n, dtype=np.int64)
    ramp = max(1, int(round(limits.ramp_time / dt)))
    args = (
        n, dt, ramp, step_fn, plant_params, plant_work, x, aux, sensor, sensor_params, np.zeros(2),
        controller, ctrl_params, ctrl_state, np.zeros(2), supervisor, sup_params, sup_state,
        ref, rec_x, rec_y, rec_u, rec_aux, rec_status,
    )  # fmt: skip
    return LoopSetup(args=args, time=t, actuator=act, dt=dt, multibody=multibody)


@dataclass
class LoopSetup:
    """The arguments of :func:`rehabkit.sim.loop.run_fixed_rate` for one run, and what interprets its record."""

    args: tuple
    time: NDArray
    actuator: ScrewActuator
    dt: float
    multibody: object = None  # the MuJoCo model and data a multibody plant steps (kept alive with the run)

    @property
    def reference(self) -> NDArray:
        return self.args[18]

    @property
    def records(self) -> tuple:
        return self.args[19:]


def run_closed_loop(
    geometry: AnkleGeometry,
    mode,
    time: NDArray,
    angles: NDArray,
    rates: NDArray,
    accels: NDArray,
    actuator: ScrewActuator | None = None,
    gains: ControllerGains | None = None,
    limits: SupervisorLimits | None = None,
    masses: AnkleMassModel = PROTOTYPE_MASSES,
    passive_torque: bool = True,
    quantize: bool = True,
    faults: tuple[Fault, ...] = (),
    coordinate_locked: bool = True,
    plant: str = "model",
) -> ClosedLoopResult:
    """Simulate the closed loop over the reference ``angles(time)`` (rad; ``time`` at the control period).

    The plant starts at rest at the reference's first pose. Mode 2 runs the robot as built, psi_y
    locked (D21): a one-DOF plant driven by both actuators, whose readings and commands are
    projected onto that DOF (``coordinate_locked=False``: the commands are not, for comparison).
    """
    setup = build_closed_loop(geometry, mode, time, angles, rates, accels, actuator, gains, limits, masses,
                              passive_torque, quantize, faults, coordinate_locked, plant)  # fmt: skip
    count, reason, stop_tick = run_fixed_rate(*setup.args)
    return result_from_record(setup, count, reason, stop_tick)


def result_from_record(setup: LoopSetup, count: int, reason: int, stop_tick: int) -> ClosedLoopResult:
    """Package the first ``count`` recorded ticks of a run and compute its metrics."""
    t, ref = setup.time, setup.reference
    rec_x, rec_y, rec_u, rec_aux, rec_status = setup.records
    result = ClosedLoopResult(
        time=t[:count],
        reference=ref[:count],
        state=rec_x[:count],
        measured=rec_y[:count],
        voltage=rec_u[:count],
        aux=rec_aux[:count],
        status=rec_status[:count],
        stop_reason=StopReason(int(reason)),
        stop_time=float(t[stop_tick]) if stop_tick >= 0 else None,
        plant="model" if setup.multibody is None else "mujoco",
    )
    result.metrics = _metrics(result, setup.actuator, setup.dt)
    return result


def _metrics(r: ClosedLoopResult, act: ScrewActuator, dt: float) -> dict:
    valid = ~np.isnan(r.measured).any(axis=1)
    err = r.measured - r.reference[:, :2]
    true_err = r.state[:, :2] - r.reference[:, :2]
    # platform error from the forward kinematics of the encoder readings (thesis Fig. 6.10c), while
    # the supervisor was estimating the pose (it stops at a stop)
    est_ok = valid.copy()
    if r.stop_time is not None:
        est_ok &= r.time < r.stop_time
    perr = r.aux[:, 7:10] - r.reference[:, 6:9]
    if not valid.all():  # masks copy: only when a reading was missing
        err = err[valid]
    if not est_ok.all():
        perr = perr[est_ok]
    return {
        "duration_s": float(r.time[-1] + dt - r.time[0]),
        "max_actuator_error_mm": max_abs(err) * 1e3,
        "rms_actuator_error_mm": float(rms(err)) * 1e3,
        "max_true_actuator_error_mm": max_abs(true_err) * 1e3,
        "max_platform_error_deg": math.degrees(max_abs(perr)),
        "max_voltage_V": max_abs(r.voltage),
        "max_load_N": max_abs(r.loads),
        "time_at_voltage_limit_s": time_at_limit(r.voltage, act.voltage_limit, dt),
        "max_speed_mm_s": max_abs(r.state[:, 2:4]) * 1e3,
        "max_motor_speed_rpm": max_abs(r.state[:, 2:4]) * 60.0 / act.lead,
        "stopped": r.stop_reason is not StopReason.NONE,
        "stop_reason": None if r.stop_reason is StopReason.NONE else r.stop_reason.label,
        "stop_time_s": r.stop_time,
        "plant": r.plant,
    } | ({"max_constraint_violation_m": max_abs(r.constraint_violation)} if r.plant == "mujoco" else {})


__all__ += ["encoder_sensor", "backstepping_eso_controller", "ankle_supervisor", "OperatingMode"]
