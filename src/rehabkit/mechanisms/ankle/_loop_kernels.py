"""Compiled loop components of the ankle robot: plants, encoder sensors, controllers, supervisors, loop kernels.

The parameter and work types, what each field means and the ``make_*`` functions that build them
are in :mod:`rehabkit.mechanisms.ankle.plant` (the plants) and
:mod:`rehabkit.mechanisms.ankle.closed_loop` (the rest); the signal layouts in
:mod:`rehabkit.mechanisms.ankle.signals`. The component signatures are those of
:mod:`rehabkit.sim.loop`. Everything here is compiled without numba's runtime and allocates nothing.

Two loop kernels bind the components for the analytic plant: :func:`advance_mode_1` (mode 1, two
DOF) and :func:`advance_mode_2_locked` (mode 2 as built, psi_y locked, one DOF); the MuJoCo plant's
are in :mod:`rehabkit.multibody._ankle_kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rehabkit.control._kernels import admittance_step, backstepping_voltage, eso_step, observer3_step, saturate
from rehabkit.core._kernels import cross3
from rehabkit.mechanisms.ankle._kinematics_kernels import (
    locked_slider_motion,
    newton_kernel,
    rotate_mode,
    slider_motion_kernel,
)
from rehabkit.mechanisms.ankle.signals import Aux, Estimate, Platform, Ref
from rehabkit.patient._kernels import patient_torque_into
from rehabkit.sensors._imu_kernels import (
    attitude_update,
    imu_sample,
    motion_from_poses,
    quaternion_to_matrix,
    rotation_angle,
    rotation_into,
)
from rehabkit.sim._loop_kernels import advance
from rehabkit.sim.safety import StopReason

__all__ = [
    "platform_load",
    "det_a_of_pose",
    "passive_torque_value",
    "track_pose",
    "plant_output",
    "plant_step",
    "locked_plant_start",
    "locked_plant_step",
    "encoder_sensor",
    "locked_encoder_sensor",
    "backstepping_eso_controller",
    "locked_backstepping_eso_controller",
    "ankle_supervisor",
    "locked_supervisor",
    "ankle_stop",
    "locked_ankle_stop",
    "advance_mode_1",
    "advance_mode_2_locked",
    "locked_measured_output",
]


# --- the mechanism's loads and singularity measure --------------------------------------------------


@njit(cache=True, inline="always")
def _moment_columns(pts, q, kin):
    """``B1 x u1``, ``B2 x u2`` (the moment rows of A), the unit second RR axis s, and u1z, u2z."""
    guide_x, c, rods = kin.guide_x, kin.c, kin.rod_lengths
    u00 = (pts[0, 0] - guide_x[0]) / rods[0]
    u01 = (pts[0, 1] + c) / rods[0]
    u02 = (pts[0, 2] - q[0]) / rods[0]
    u10 = (pts[1, 0] - guide_x[1]) / rods[1]
    u11 = (pts[1, 1] + c) / rods[1]
    u12 = (pts[1, 2] - q[1]) / rods[1]
    if kin.mode == 1:
        s0, s1, s2 = pts[1, 0] - pts[0, 0], pts[1, 1] - pts[0, 1], pts[1, 2] - pts[0, 2]
    else:
        s0, s1, s2 = pts[1, 0] + pts[0, 0], pts[1, 1] + pts[0, 1], pts[1, 2] + pts[0, 2]
    ns = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    a0, a1, a2 = cross3(pts[0, 0], pts[0, 1], pts[0, 2], u00, u01, u02)
    b0, b1, b2 = cross3(pts[1, 0], pts[1, 1], pts[1, 2], u10, u11, u12)
    return a0, a1, a2, b0, b1, b2, s0 / ns, s1 / ns, s2 / ns, u02, u12


@njit(cache=True, inline="always")
def passive_torque_value(mp_coeffs, psi_x):
    """M_P(psi_x) (N m) of eq. (4.79)/(6.31): the polynomial ``mp_coeffs`` (highest power first) in degrees."""
    deg = psi_x * 180.0 / math.pi
    mp = 0.0
    for coef in mp_coeffs:
        mp = mp * deg + coef
    return mp


@njit(cache=True, inline="always")
def weight_moment(load, pts):
    """The moment about O (3 numbers) of the platform's weight at G5 = R g5, from the rotated points ``pts``.

    ``g5 = g5_local[0] b1 + g5_local[1] b2 + g5_local[2] (b1 x b2)`` in the home points' basis, so that ``R g5``
    follows from the rotated points without trigonometry; ``load`` is a
    :class:`~rehabkit.mechanisms.ankle.plant.PlatformLoad`.
    """
    g5_local, m5, gravity = load.g5_local, load.m5, load.gravity
    cx, cy, cz = cross3(pts[0, 0], pts[0, 1], pts[0, 2], pts[1, 0], pts[1, 1], pts[1, 2])
    gx = g5_local[0] * pts[0, 0] + g5_local[1] * pts[1, 0] + g5_local[2] * cx
    gy = g5_local[0] * pts[0, 1] + g5_local[1] * pts[1, 1] + g5_local[2] * cy
    gz = g5_local[0] * pts[0, 2] + g5_local[1] * pts[1, 2] + g5_local[2] * cz
    return cross3(gx, gy, gz, m5 * gravity[0], m5 * gravity[1], m5 * gravity[2])


@njit(cache=True, inline="always")
def platform_load(kin, load, pts, psi, q, xi, tau):
    """Carriage loads ``xi`` (2,) for platform points ``pts`` (2, 3) and angles ``psi``; returns det A (m^3).

    ``load`` is a :class:`~rehabkit.mechanisms.ankle.plant.PlatformLoad`, ``tau`` (3,) the patient's generalised
    torques on ``(psi_x, psi_y, psi_z)``. The platform's moment balance about O,
    ``[B1 x u1 | B2 x u2 | n] (f1, f2, tau_c) = -(M_P(psi_x) x_hat + tau_x e_x + tau_y y_hat + G5 x W5)``, solved by
    Cramer's rule, gives the rod forces and ``xi_i = f_i u_iz``; ``e_x = R_y(psi_y) x_hat`` is the flexion axis
    (mode 1's ``R = R_y(psi_y) R_x(psi_x)``), and a moment ``tau_x e_x + tau_y y_hat`` does the work
    ``tau_x psi_x' + tau_y psi_y'``. ``det A`` is the determinant of the moment block ``[B1 x u1; B2 x u2; s x c j]``
    of (4.44). The readable form is :func:`rehabkit.mechanisms.ankle.plant.carriage_loads`.
    """
    a0, a1, a2, b0, b1, b2, s0, s1, s2, u02, u12 = _moment_columns(pts, q, kin)
    n0, n1, n2 = cross3(0.0, 1.0, 0.0, s0, s1, s2)
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    w0, w1, w2 = weight_moment(load, pts)
    cy, sy = math.cos(psi[1]), math.sin(psi[1])
    mp = load.passive * passive_torque_value(load.mp_coeffs, psi[0])
    r0, r1, r2 = -(mp + tau[0] * cy + w0), -(tau[1] + w1), -(w2 - tau[0] * sy)
    # Cramer's rule on [a | b | n] (f1, f2, tau) = r
    det3 = a0 * (b1 * n2 - b2 * n1) - b0 * (a1 * n2 - a2 * n1) + n0 * (a1 * b2 - a2 * b1)
    f1 = (r0 * (b1 * n2 - b2 * n1) - b0 * (r1 * n2 - r2 * n1) + n0 * (r1 * b2 - r2 * b1)) / det3
    f2 = (a0 * (r1 * n2 - r2 * n1) - r0 * (a1 * n2 - a2 * n1) + n0 * (a1 * r2 - a2 * r1)) / det3
    xi[0] = f1 * u02
    xi[1] = f2 * u12
    c0, c1, c2 = cross3(s0, s1, s2, 0.0, kin.c, 0.0)
    return a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)


@njit(cache=True, inline="always")
def det_a_of_pose(pts, q, kin):
    """det A (m^3) of (4.44) at platform points ``pts`` and sliders ``q``: the determinant of its moment block."""
    a0, a1, a2, b0, b1, b2, s0, s1, s2, _, _ = _moment_columns(pts, q, kin)
    c0, c1, c2 = cross3(s0, s1, s2, 0.0, kin.c, 0.0)
    return a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)


@njit(cache=True, inline="always")
def track_pose(kin, q, history, psi, pts):
    """Forward kinematics along a trajectory: Newton from the linear extrapolation of the last two poses.

    ``history`` (3, 3) holds the previous and the last pose (NaN in row 0 before the second call),
    updated, and scratch in row 2 (:func:`rehabkit.mechanisms.ankle.plant.pose_history`). Returns
    Newton's iteration count, -1 on failure.
    """
    guess = history[2]
    for i in range(3):
        last = history[1, i]
        guess[i] = last if math.isnan(history[0, i]) else 2.0 * last - history[0, i]
    it, res = newton_kernel(kin, q, guess, 1e-12, 50, psi, pts)
    if it < 0 and not math.isnan(history[0, 0]):  # the extrapolation overshot: start from the last pose
        it, res = newton_kernel(kin, q, history[1], 1e-12, 50, psi, pts)
    if it >= 0:
        for i in range(3):
            history[0, i] = history[1, i]
            history[1, i] = psi[i]
    return it


@njit(cache=True, inline="always")
def actuator_zoh_step(q, v, coeffs, drive):
    """One exact zero-order-hold step of ``q'' = -rate q' + drive`` with ``zoh_coefficients``."""
    e, f, g = coeffs[0], coeffs[1], coeffs[2]
    return q + f * v + g * drive, e * v + f * drive


@njit(cache=True, inline="always")
def applied_voltage(u, drv):
    """The bridge's average voltage for the command ``u`` (V): saturated, the duty quantised to its steps."""
    supply = drv.supply
    if not math.isfinite(u):  # never full voltage for a command that is not a number
        return 0.0
    if drv.duty_steps <= 0.0:
        return max(-supply, min(supply, u))
    duty = max(-1.0, min(1.0, u / supply))
    return math.floor(duty * drv.duty_steps + 0.5) / drv.duty_steps * supply


@njit(cache=True, inline="always")
def terminal_voltage(u, bridge, drv):
    """The voltage on the motor's terminals for the command ``u`` through a bridge in mode ``bridge``
    (:class:`~rehabkit.actuators.hbridge.BridgeMode`): the duty's average driving, 0 braking, NaN coasting
    (the bridge open: no current flows)."""
    if bridge == 2:
        return np.nan
    return 0.0 if bridge == 1 else applied_voltage(u, drv)


@njit(cache=True, inline="always")
def coulomb_friction(j, direction, xi, drv):
    """The friction (m/s^2, >= 0) against a motion of carriage ``j`` in ``direction`` (+-1) under its load ``xi``.

    The drive train's ``k_m i_0``, and the thread's share of the load: Shigley's raising friction when the
    motion opposes the load (``direction xi > 0``), the lowering friction when the load drives it.
    """
    if direction * xi > 0.0:
        return drv.friction[j] + drv.raising[j] * abs(xi)
    return drv.friction[j] + drv.lowering[j] * abs(xi)


@njit(cache=True, inline="always")
def motor_acceleration(j, u, bridge, i0, drv):
    """The carriage acceleration the motor gives over a period (no load, no friction) and the terminal voltage.

    ``bridge`` is a :class:`~rehabkit.actuators.hbridge.BridgeMode` value: drive (the duty's average),
    brake (terminals shorted, 0 V) or coast (no current: returns NaN as the voltage).
    """
    volts = terminal_voltage(u, bridge, drv)
    if math.isnan(volts):
        return 0.0, volts
    acc = drv.gain_u[j] * volts
    if drv.gain_i[j] != 0.0:
        acc += drv.gain_i[j] * i0
    return acc, volts


@njit(cache=True, inline="always")
def end_current(j, dt, i0, volts, travel, drv):
    """The armature current at the end of a period: relaxed from ``i0`` toward ``(u - k_e q'/p)/R_a``."""
    if math.isnan(volts):  # coasting: the bridge is open
        return 0.0
    target = (volts - drv.ke_p[j] * travel / dt) * drv.inv_r[j]
    return drv.decay[j] * i0 + (1.0 - drv.decay[j]) * target


@njit(cache=True, inline="always")
def drive_step(j, dt, q, v, i0, u, bridge, xi, drv):
    """One period of actuator ``j``: ``(q, q', i)`` after it, with the command, the bridge and the load held.

    The carriage's motion is integrated exactly with the Coulomb friction of :func:`coulomb_friction`
    held against it; a carriage at rest stays there while its net force is within the friction (static
    friction equal to the kinetic), and one whose velocity would reverse within the period stops.
    """
    acc, volts = motor_acceleration(j, u, bridge, i0, drv)
    motor = acc - drv.gain_xi[j] * xi
    coeffs = drv.zoh[j, 1] if bridge == 2 else drv.zoh[j, 0]
    if v != 0.0:
        direction = 1.0 if v > 0.0 else -1.0
    else:
        direction = 1.0 if motor > 0.0 else -1.0
    fc = coulomb_friction(j, direction, xi, drv)
    if fc > 0.0:
        if v == 0.0 and abs(motor) <= fc:  # static friction holds the carriage
            return q, 0.0, end_current(j, dt, i0, volts, 0.0, drv)
        qn, vn = actuator_zoh_step(q, v, coeffs, motor - direction * fc)
        if vn * direction < 0.0:  # the friction stopped it within the period
            vn = 0.0
    else:
        qn, vn = actuator_zoh_step(q, v, coeffs, motor)
    return qn, vn, end_current(j, dt, i0, volts, qn - q, drv)


# --- mode 1 (and unlocked mode 2): the two actuators with the platform's loads held over a period ---


@njit(cache=True, _nrt=False, inline="always")
def plant_output(x, params, work, aux):
    """Platform pose and carriage loads of the state ``x``: fills ``aux`` (pose, loads, det A, FK flag, the patient's
    torque) and the held load in ``work.xi``. The patient's torque is at ``work.patient[0]`` (s), at the pose and its
    rates over the last period (the pose differentiated)."""
    kin = params.kin
    xi = work.xi
    q = x[:2]
    tau = work.patient[1:4]
    if track_pose(kin, q, work.history, work.psi, work.pts) < 0:
        aux[Aux.FK_FAILED] = 1.0
        xi[0] = 0.0
        xi[1] = 0.0
        for i in range(3):
            work.platform[i] = np.nan  # no pose: the IMU model gives no sample
            tau[i] = 0.0
    else:
        aux[Aux.FK_FAILED] = 0.0
        for i in range(3):
            aux[Aux.PSI_X + i] = work.psi[i]
            work.platform[i] = work.psi[i]  # Platform.PSI_X ...: the IMU model differentiates the pose
        load = params.load
        h = work.history
        if math.isnan(h[0, 0]):
            r0 = r1 = r2 = 0.0
        else:  # the pose's rates over the last period, for the patient's damping and reflex
            r0, r1, r2 = (h[1, 0] - h[0, 0]) / load.dt, (h[1, 1] - h[0, 1]) / load.dt, (h[1, 2] - h[0, 2]) / load.dt
        psi = work.psi
        if load.patient.enabled != 0.0:
            patient_torque_into(work.patient[0], psi[0], psi[1], psi[2], r0, r1, r2, load.patient, tau)
        det = platform_load(kin, load, work.pts, psi, q, xi, tau)
        aux[Aux.DET_A] = det / params.det_scale
        mp = load.passive * passive_torque_value(load.mp_coeffs, psi[0])
        aux[Aux.PATIENT_X] = tau[0] + mp * math.cos(psi[1])  # M_P about X: its share on psi_x
        aux[Aux.PATIENT_Y] = tau[1]
        aux[Aux.PATIENT_Z] = 0.0
    aux[Aux.LOAD_1] = xi[0]
    aux[Aux.LOAD_2] = xi[1]


@njit(cache=True, _nrt=False)
def plant_step(t, dt, x, u, params, work, aux):
    """Advance the two actuators over ``dt`` with the commands ``u`` and the loads held, then update the outputs.

    ``u`` = (u1, u2, bridge1, bridge2); each actuator is :func:`drive_step` (with ``L_a = 0``, no friction
    and an ideal bridge, (6.8) integrated exactly); a seized actuator (``t >= params.stall_time``)
    keeps its carriage where it is, its current building toward the stall current. On a device
    (``params.measured``) the state is the measured one and only the outputs are computed.
    """
    work.patient[0] = t + dt  # the outputs' time
    if params.measured != 0.0:
        plant_output(x, params, work, aux)
        return
    xi = work.xi
    drv = params.drive
    for j in range(2):
        bridge = int(u[2 + j])
        if t >= params.stall_time[j]:  # a seized actuator: the carriage stays where it is
            x[2 + j] = 0.0
            _, volts = motor_acceleration(j, u[j], bridge, x[4 + j], drv)
            x[4 + j] = end_current(j, dt, x[4 + j], volts, 0.0, drv)
            continue
        x[j], x[2 + j], x[4 + j] = drive_step(j, dt, x[j], x[2 + j], x[4 + j], u[j], bridge, xi[j], drv)
    plant_output(x, params, work, aux)


# --- mode 2 as built: psi_y locked, one degree of freedom driven by two actuators -----------------
#
# With the locking piece (thesis §5.4) the platform turns about Z only (R = R_z(theta), theta = psi_z)
# and the sliders follow q_i = f_i(theta) (locked_slider_motion). Each actuator obeys (6.8),
# m_i q_i'' + c_i q_i' + xi_i = F_i with m_i = J_eq/p, c_i = alpha/p, F_i = beta u_i / p (in the
# plant's gains: m_i = 1/gain_xi, c_i = rate/gain_xi, F_i = gain_u u_i/gain_xi). The rods and platform
# are massless here as in mode 1, so the carriages' power goes into the load: sum xi_i q_i' = -M_z theta',
# i.e. sum s_i xi_i = -M_z with s_i = f_i'. Multiplying each actuator's equation by s_i and summing
# eliminates the (statically indeterminate) loads:
#
#     (sum m_i s_i^2) theta'' = sum s_i F_i + M_z - (sum m_i s_i k_i) theta'^2 - (sum c_i s_i^2) theta',
#
# k_i = f_i''. Over a period the configuration-dependent terms are held (as the loads are in mode 1)
# and the linear damping is integrated exactly. The loads then follow from each actuator's equation.
# M_z is the moment of the platform's weight about Z (the passive torque M_P(psi_x) acts about X,
# with psi_x = 0 here, and does no work).


@njit(cache=True, inline="always")
def _locked_load_moment(theta, cog, m5, gravity):
    """M_z of the platform's weight at psi_z = ``theta``: (R_z cog) x (m5 g), Z component."""
    ct, st = math.cos(theta), math.sin(theta)
    gx = ct * cog[0] - st * cog[1]
    gy = st * cog[0] + ct * cog[1]
    return m5 * (gx * gravity[1] - gy * gravity[0])


@njit(cache=True, inline="always")
def locked_plant_output(x, params, work, aux):
    """Sliders, platform angle and transmission of the locked state: ``x`` and the plant's ``aux``."""
    motion, qs, xi = work.motion, work.qs, work.xi
    if not locked_slider_motion(params.kin, motion[0], work.d, qs):
        aux[Aux.FK_FAILED] = 1.0
        work.platform[2] = np.nan  # no pose: the IMU model gives no sample
        return
    aux[Aux.FK_FAILED] = 0.0
    work.platform[0] = 0.0  # Platform.PSI_X ...: the IMU model differentiates the pose
    work.platform[1] = 0.0
    work.platform[2] = motion[0]
    x[0] = qs[0]
    x[1] = qs[1]
    x[2] = qs[2] * motion[1]
    x[3] = qs[3] * motion[1]
    aux[Aux.PSI_X] = 0.0
    aux[Aux.PSI_Y] = 0.0
    aux[Aux.PSI_Z] = motion[0]
    aux[Aux.LOAD_1] = xi[0]
    aux[Aux.LOAD_2] = xi[1]
    aux[Aux.DET_A] = math.sqrt(qs[2] * qs[2] + qs[3] * qs[3]) / params.trans_scale
    aux[Aux.PATIENT_X] = 0.0
    aux[Aux.PATIENT_Y] = 0.0
    aux[Aux.PATIENT_Z] = work.patient[3]


@njit(cache=True, inline="always")
def _locked_patient(t, params, work):
    """The patient's torque on psi_z (N m) at ``t`` and the plant's (psi_z, psi_z'), kept in ``work.patient``."""
    if params.patient.enabled == 0.0:
        return 0.0
    tau = work.patient[1:4]
    patient_torque_into(t, 0.0, 0.0, work.motion[0], 0.0, 0.0, work.motion[1], params.patient, tau)
    work.patient[0] = t
    return tau[2]


@njit(cache=True, _nrt=False)
def locked_plant_start(x, params, work, aux):
    """Before the first step: the outputs, and the least-squares static split of the load (a plant at rest)."""
    qs, xi = work.qs, work.xi
    tau_z = _locked_patient(0.0, params, work)
    locked_plant_output(x, params, work, aux)
    mz = _locked_load_moment(work.motion[0], params.cog, params.m5, params.gravity)
    if params.patient.enabled != 0.0:  # (not adding a zero: the loads keep their bits, signed zeros included)
        mz += tau_z
    ss = qs[2] * qs[2] + qs[3] * qs[3]
    for j in range(2):
        xi[j] = -mz * qs[2 + j] / ss
    aux[Aux.LOAD_1] = xi[0]
    aux[Aux.LOAD_2] = xi[1]


@njit(cache=True, inline="always")
def _locked_actuator(j, u, x, drv):
    """Actuator ``j`` of the locked plant over a period: its damping rate, terminal voltage (NaN coasting),
    the motor's acceleration and the start current's part of it."""
    volts = terminal_voltage(u[j], int(u[2 + j]), drv)
    if math.isnan(volts):
        return drv.rate[j, 1], volts, 0.0, 0.0
    extra = drv.gain_i[j] * x[4 + j] if drv.gain_i[j] != 0.0 else 0.0
    return drv.rate[j, 0], volts, drv.gain_u[j] * volts, extra


@njit(cache=True, inline="always")
def _plus(a, b):
    """``a + b``, leaving ``a`` as it is (its sign of zero too) when ``b`` is zero."""
    return a if b == 0.0 else a + b


@njit(cache=True, inline="always")
def _locked_friction(j, s, direction, xi, drv):
    """Carriage ``j``'s friction (m/s^2, signed) when the platform moves in ``direction``, and its magnitude."""
    dj = 1.0 if s * direction > 0.0 else -1.0
    fc = coulomb_friction(j, dj, xi, drv)
    return -dj * fc, fc


@njit(cache=True, _nrt=False)
def locked_plant_step(t, dt, x, u, params, work, aux):
    """One period of the locked mode-2 plant (see the block comment above) with the commands ``u`` held.

    ``aux`` loads are those over the period just simulated (at its start); ``aux[Aux.DET_A]`` is the
    transmission |dq/dpsi_z| relative to home. A seized actuator stops the whole platform. Each
    actuator's motor and bridge are :func:`motor_acceleration`'s; its Coulomb friction
    (:func:`coulomb_friction`, under the load of the period before) opposes its own carriage's motion,
    and the platform at rest stays there while the net moment is within the sum of the frictions.
    """
    if params.measured != 0.0:
        locked_measured_output(x, params, work, aux)
        return
    drv, stall_time = params.drive, params.stall_time
    gain_u, gain_xi = drv.gain_u, drv.gain_xi
    motion, qs, xi = work.motion, work.qs, work.xi
    th, om = motion[0], motion[1]
    tau_z = _locked_patient(t, params, work)  # held over the period, as the configuration's terms
    rate0, volts0, motor0, extra0 = _locked_actuator(0, u, x, drv)
    rate1, volts1, motor1, extra1 = _locked_actuator(1, u, x, drv)
    if t >= stall_time[0] or t >= stall_time[1]:
        motion[1] = 0.0
        x[4] = end_current(0, dt, x[4], volts0, 0.0, drv)
        x[5] = end_current(1, dt, x[5], volts1, 0.0, drv)
        locked_plant_output(x, params, work, aux)
        return
    s0, k0, m0 = qs[2], qs[4], 1.0 / gain_xi[0]
    s1, k1, m1 = qs[3], qs[5], 1.0 / gain_xi[1]
    meff = m0 * s0 * s0 + m1 * s1 * s1
    ceff = rate0 * m0 * s0 * s0 + rate1 * m1 * s1 * s1
    force = 0.0
    if not math.isnan(volts0):
        force += s0 * gain_u[0] * volts0 * m0
    if not math.isnan(volts1):
        force += s1 * gain_u[1] * volts1 * m1
    force += s0 * extra0 * m0
    force += s1 * extra1 * m1
    curv = m0 * s0 * k0 + m1 * s1 * k1
    load = force + _locked_load_moment(th, params.cog, params.m5, params.gravity) - curv * om * om
    if params.patient.enabled != 0.0:
        load += tau_z
    direction = (1.0 if om > 0.0 else -1.0) if om != 0.0 else (1.0 if load > 0.0 else -1.0)
    fric0, fc0 = _locked_friction(0, s0, direction, xi[0], drv)
    fric1, fc1 = _locked_friction(1, s1, direction, xi[1], drv)
    held = abs(s0) * m0 * fc0 + abs(s1) * m1 * fc1
    if held > 0.0 and om == 0.0 and abs(load) <= held:  # static friction holds the platform
        # the friction that balances the net moment, shared by each carriage's capacity |s_i| m_i fc_i, so
        # that the loads keep the power balance sum s_i xi_i = -M_z
        f0 = -load * (1.0 if s0 > 0.0 else -1.0) * fc0 / held
        f1 = -load * (1.0 if s1 > 0.0 else -1.0) * fc1 / held
        xi[0] = (motor0 + extra0 + f0) / gain_xi[0]
        xi[1] = (motor1 + extra1 + f1) / gain_xi[1]
        x[4] = end_current(0, dt, x[4], volts0, 0.0, drv)
        x[5] = end_current(1, dt, x[5], volts1, 0.0, drv)
        locked_plant_output(x, params, work, aux)
        return
    lam = ceff / meff
    drive = (load - direction * held) / meff if held > 0.0 else load / meff
    acc = drive - lam * om
    qdd0 = s0 * acc + k0 * om * om
    qdd1 = s1 * acc + k1 * om * om
    xi[0] = (_plus(_plus(motor0, extra0), fric0) - qdd0 - rate0 * s0 * om) / gain_xi[0]
    xi[1] = (_plus(_plus(motor1, extra1), fric1) - qdd1 - rate1 * s1 * om) / gain_xi[1]
    if lam * dt < 1e-9:
        e, f, g = 1.0, dt, 0.5 * dt * dt
    else:
        e = math.exp(-lam * dt)
        f = (1.0 - e) / lam
        g = (dt - f) / lam
    motion[0] = th + f * om + g * drive
    motion[1] = e * om + f * drive
    if held > 0.0 and motion[1] * direction < 0.0:  # the friction stopped it within the period
        motion[1] = 0.0
    x[4] = end_current(0, dt, x[4], volts0, s0 * (motion[0] - th), drv)
    x[5] = end_current(1, dt, x[5], volts1, s1 * (motion[0] - th), drv)
    locked_plant_output(x, params, work, aux)


# --- a device's plant on the host: the state is what the device measured ------------------------------
#
# In a live session (rehabkit.devices.host) the plant is the robot: the host writes each tick's readings
# into x (the carriages' positions from the encoder counts, their speeds by difference, the currents' from the
# current sense) and the IMU's registers into the platform array (Platform.SENSED = 2). The plant steps, given
# ``params.measured``, then only compute the outputs of that state (the pose by forward kinematics, the
# model's carriage loads), so that the loop kernels, the sensor, controller, supervisor and stopper are the
# offline loop's, unchanged.


@njit(cache=True, _nrt=False)
def locked_measured_output(x, params, work, aux):
    """Mode 2 (psi_y locked) on a device (``params.measured``): psi_z by least squares from the measured sliders
    (Gauss-Newton from the last estimate), its rate from theirs, then the locked plant's outputs and the static
    load split (the measured ``x`` is kept as it is)."""
    motion, qs, xi = work.motion, work.qs, work.xi
    th = motion[0]
    ss = 0.0
    solved = math.isfinite(x[0]) and math.isfinite(x[1])
    for _ in range(30):
        if not solved:
            break
        if not locked_slider_motion(params.kin, th, work.d, qs):
            solved = False
            break
        ss = qs[2] * qs[2] + qs[3] * qs[3]
        step = (qs[2] * (qs[0] - x[0]) + qs[3] * (qs[1] - x[1])) / ss
        th -= step
        if abs(step) < 1e-13:
            break
    if not (solved and math.isfinite(th) and locked_slider_motion(params.kin, th, work.d, qs)):
        aux[Aux.FK_FAILED] = 1.0
        work.platform[2] = np.nan
        return
    ss = qs[2] * qs[2] + qs[3] * qs[3]
    motion[0] = th
    motion[1] = (qs[2] * x[2] + qs[3] * x[3]) / ss if math.isfinite(x[2]) and math.isfinite(x[3]) else 0.0
    mz = _locked_load_moment(th, params.cog, params.m5, params.gravity)
    for j in range(2):
        xi[j] = -mz * qs[2 + j] / ss
    aux[Aux.FK_FAILED] = 0.0
    work.platform[0] = 0.0
    work.platform[1] = 0.0
    work.platform[2] = th
    aux[Aux.PSI_X] = 0.0
    aux[Aux.PSI_Y] = 0.0
    aux[Aux.PSI_Z] = th
    aux[Aux.LOAD_1] = xi[0]
    aux[Aux.LOAD_2] = xi[1]
    aux[Aux.DET_A] = math.sqrt(ss) / params.trans_scale


# --- sensors -----------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _encoder_readings(t, x, enc, last, y):
    """Quantised slider positions; a dropped encoder reads NaN (status 1); a spike adds its size once; a slipped
    coupling reads ``enc.slip_size`` off its carriage from ``enc.slip_time`` on.

    A reading that jumps from the last accepted one by more than ``enc.jump`` (a speed no carriage can
    reach) is rejected: it reads NaN with status 4. ``last`` (2,) holds the last accepted readings.
    """
    status = 0
    for j in range(2):
        if t >= enc.dropout_time[j]:
            y[j] = np.nan
            status = 1
            continue
        position = x[j] + enc.slip_size if t >= enc.slip_time[j] else x[j]
        reading = np.round(position * enc.counts) / enc.counts
        if not math.isfinite(reading):  # no count from a state that is not a number: a missing reading
            y[j] = np.nan
            status = 1
            continue
        if abs(t - enc.spike_time[j]) < 0.5 * enc.dt:
            reading += enc.spike_size
        if abs(reading - last[j]) > enc.jump:
            y[j] = np.nan
            if status == 0:
                status = 4
        else:
            y[j] = reading
            last[j] = reading
    return status


# --- the platform IMU (mechanisms.ankle.platform_imu) ------------------------------------------------


@njit(cache=True, inline="always")
def imu_read(t, p, platform, w, y):
    """Sample the platform IMU when its period comes (every ``p.every`` ticks) and update its attitude.

    The true motion is the plant's (``platform``, :class:`~rehabkit.mechanisms.ankle.signals.Platform`): a
    multibody plant's sensed rate and force, or the analytic plant's pose, differentiated over the last three
    samples. The registers (:func:`~rehabkit.sensors._imu_kernels.imu_sample`) freeze from ``p.stuck_time``;
    ``y[2:8]`` get the rate and force the registers read (SI), held between samples. A sample that is not a
    number has status 1; registers unchanged for ``p.stuck_samples`` samples (impossible with the device's
    noise) status 5, stuck; neither updates the attitude. ``w.state[FRESH]`` is 1.0 in a tick with a new
    estimate.
    """
    st = w.state
    st[3] = 0.0  # ImuState.FRESH
    if p.enabled == 0.0:
        for i in range(6):
            y[2 + i] = np.nan
        st[1] = 1.0
        return
    if st[0] > 0.0:  # ImuState.WAIT
        st[0] -= 1.0
        return
    st[0] = p.every - 1.0
    _imu_sample(t, p, platform, w, y)


@njit(cache=True, _nrt=False)  # called, not inlined: inlined into each loop kernel it would multiply its compile time
def _imu_sample(t, p, platform, w, y):
    """One sample of :func:`imu_read` (compiled once, called every ``p.every`` ticks)."""
    st = w.state
    if platform[Platform.SENSED] == 2.0:  # a device's registers as it read them (the host of a live session)
        for i in range(3):
            w.counts[i] = platform[Platform.OMEGA_X + i]
            w.counts[3 + i] = platform[Platform.FORCE_X + i]
    elif platform[Platform.SENSED] != 0.0:
        for i in range(3):
            w.omega[i] = platform[Platform.OMEGA_X + i]
            w.force[i] = platform[Platform.FORCE_X + i]
    else:
        for k in range(2):
            for i in range(3):
                for j in range(3):
                    w.poses[k, i, j] = w.poses[k + 1, i, j]
        if p.mode == 1:
            rotation_into(1, platform[Platform.PSI_X], platform[Platform.PSI_Y], w.poses[2])
        else:
            rotation_into(2, platform[Platform.PSI_Y], platform[Platform.PSI_Z], w.poses[2])
        motion_from_poses(w.poses[0], w.poses[1], w.poses[2], p.point, p.gravity, p.h, w.omega, w.force)
    if t < p.stuck_time and platform[Platform.SENSED] != 2.0:
        imu_sample(w.omega, w.force, p.device, w.filt, w.rng, w.counts)
    counts = w.counts
    same = True
    for i in range(6):
        if not math.isfinite(counts[i]):
            for k in range(6):
                y[2 + k] = np.nan
            st[1] = 1.0
            st[2] = 0.0
            return
        if counts[i] != w.last[i]:
            same = False
        w.last[i] = counts[i]
    st[2] = st[2] + 1.0 if same else 0.0
    for i in range(3):
        y[2 + i] = counts[i] * p.device.gyro_lsb
        y[5 + i] = counts[3 + i] * p.device.accel_lsb
    if p.device.noise != 0.0 and st[2] + 1.0 >= p.stuck_samples:
        st[1] = 5.0
        return
    st[1] = 0.0
    for i in range(3):
        rate = y[2 + i] - w.bias[i]
        w.mean_rates[i] = 0.5 * (rate + w.rates[i])  # the trapezoid over the period (the rectangle leads by h/2)
        w.rates[i] = rate
        w.spec[i] = y[5 + i] - w.bias[3 + i]
    if st[4] > 0.0:  # the first sample is at the first pose, where the filter starts: nothing to integrate yet
        attitude_update(w.q, w.mean_rates, w.spec, p.up, w.correction, p.attitude, p.h)
        quaternion_to_matrix(w.q, w.rot)
    st[3] = 1.0
    st[4] += 1.0


@njit(cache=True, inline="always")
def _leg_slider(kin, leg, a, b):
    """Mode 1: slider ``leg`` at psi_x = ``a``, psi_y = ``b`` (minus branch, 4.48) and its derivative in ``b``."""
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    home = kin.home_points
    x, y, z, _, _, _, xb, yb, zb = rotate_mode(0, ca, sa, cb, sb, home[leg, 0], home[leg, 1], home[leg, 2])
    dx, dy = x - kin.guide_x[leg], y + kin.c
    rad = kin.rod_lengths[leg] ** 2 - dx * dx - dy * dy
    if not rad > 0.0:
        return np.nan, np.nan
    root = math.sqrt(rad)
    return z - root, zb + (dx * xb + dy * yb) / root


@njit(cache=True, _nrt=False)  # called, not inlined: inlined into each loop kernel it would multiply its compile time
def _kinematic_slider(p, w, y, lost):
    """The slider ``lost`` from the other encoder's reading and the IMU's estimate (NaN when it cannot be had).

    Mode 1: the IMU's tilt gives psi_x (gravity shows it); the other encoder then fixes psi_y (Newton on its
    slider, seeded with the IMU's psi_y), and the kinematics the lost slider. Mode 2 (psi_y locked): the other
    encoder alone fixes psi_z (seeded with the IMU's).
    """
    other = 1 - lost
    r = w.rot
    kin = p.kin
    if p.mode == 1:
        a = math.atan2(-r[1, 2], r[1, 1])
        b = math.atan2(-r[2, 0], r[0, 0])
        for _ in range(20):
            q, slope = _leg_slider(kin, other, a, b)
            if not (math.isfinite(q) and slope != 0.0):
                return np.nan
            step = (q - y[other]) / slope
            b -= step
            if abs(step) < 1e-12:
                break
        q, _ = _leg_slider(kin, lost, a, b)
        return q
    th = math.atan2(r[1, 0], r[1, 1])
    for _ in range(20):
        if not locked_slider_motion(kin, th, w.d, w.qs) or w.qs[2 + other] == 0.0:
            return np.nan
        step = (w.qs[other] - y[other]) / w.qs[2 + other]
        th -= step
        if abs(step) < 1e-12:
            break
    if locked_slider_motion(kin, th, w.d, w.qs):
        return w.qs[lost]
    return np.nan


@njit(cache=True, inline="always")
def imu_fill(y, p, w):
    """With one encoder's reading missing, the lost carriage's position from the other encoder and the IMU
    (:func:`_imu_fill`); the common case, both readings there and no encoder distrusted, inline."""
    fill = w.fill
    if w.state[6] == 0.0 and math.isnan(y[0]) == math.isnan(y[1]):
        w.raw[0] = y[0]
        w.raw[1] = y[1]
        fill[0] = np.nan
        fill[1] = np.nan
        fill[2] = 0.0
        fill[3] = 0.0
        return
    _imu_fill(y, p, w)


@njit(cache=True, _nrt=False)  # called, not inlined: inlined into each loop kernel it would multiply its compile time
def _imu_fill(y, p, w):
    """With one encoder's reading missing, the lost carriage's position from the other encoder and the IMU
    (:func:`_kinematic_slider`) into ``w.fill`` (NaN otherwise, or when the IMU has no valid estimate). An
    encoder the cross-check distrusts (``ImuState.DISTRUSTED``) reads as missing from then on."""
    fill = w.fill
    distrusted = int(w.state[6]) - 1
    fill[3] = w.state[6]
    if distrusted >= 0:
        y[distrusted] = np.nan
    w.raw[0] = y[0]
    w.raw[1] = y[1]
    missing0, missing1 = math.isnan(y[0]), math.isnan(y[1])
    fill[2] = 0.0
    if missing0 == missing1 or w.state[1] != 0.0 or w.state[4] == 0.0:
        fill[0] = np.nan
        fill[1] = np.nan
        return
    if w.state[3] == 0.0:  # between the IMU's samples the fill is held (and not fresh: the observer predicts)
        return
    lost = 0 if missing0 else 1
    fill[1 - lost] = np.nan
    fill[lost] = _kinematic_slider(p, w, y, lost)
    fill[2] = 1.0


@njit(cache=True, _nrt=False, inline="always")  # inlined: its arguments, the IMU's arrays, are many
def encoder_sensor(t, x, params, work, y):
    """The two encoders (150 counts/mm) and the platform IMU: quantised slider positions (status 1 when a
    reading is missing, 4 when one was rejected as a jump no carriage can make, its reading NaN), the IMU's
    rate and force (:func:`imu_read`), and with one reading missing the kinematic fill (:func:`imu_fill`)."""
    status = _encoder_readings(t, x, params.encoder, work.last, y)
    imu_read(t, params.imu, params.platform, work.imu, y)
    imu_fill(y, params.imu, work.imu)
    return status


@njit(cache=True, _nrt=False, inline="always")  # inlined: its arguments, the IMU's arrays, are many
def locked_encoder_sensor(t, x, params, work, y):
    """Mode 2 with psi_y locked: both encoders, projected onto the one-DOF mechanism, and the platform IMU.

    The quantised readings of :func:`encoder_sensor` give psi_z by least squares (Gauss-Newton on
    ``q_i(psi_z) = y_i``, seeded by extrapolating the last two estimates), and the readings become
    ``q_i(psi_z)``. Without the projection the two per-actuator controllers see quantisation errors
    that no motion of the rigid mechanism can remove (at home both sliders read the same offset while
    psi_z moves them oppositely), and their observers wind the actuators up against each other.
    Status: 0 valid, 1 a reading missing, 4 one rejected (as :func:`encoder_sensor`), 2 readings that
    no psi_z explains to within the limit (the encoders disagree about the rigid mechanism), 3 no psi_z
    found. ``work.estimate`` (:class:`~rehabkit.mechanisms.ankle.signals.Estimate`) is shared with
    :func:`locked_backstepping_eso_controller` and :func:`locked_supervisor`. The IMU is read as in
    :func:`encoder_sensor`.
    """
    status = _encoder_readings(t, x, params.encoder, work.last, y)
    imu_read(t, params.imu, params.platform, work.imu, y)
    imu_fill(y, params.imu, work.imu)
    if status != 0:
        return status
    est, d, qs = work.estimate, work.d, work.qs
    if math.isnan(est[Estimate.PREVIOUS]):
        th = est[Estimate.LAST]
    else:
        th = 2.0 * est[Estimate.LAST] - est[Estimate.PREVIOUS]
    converged = False
    r0 = r1 = ss = 0.0
    for _ in range(30):
        if not locked_slider_motion(params.kin, th, d, qs):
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
    if max(abs(r0), abs(r1)) > params.limit:
        return 2
    est[Estimate.PREVIOUS] = est[Estimate.LAST]
    est[Estimate.LAST] = th
    est[Estimate.TRANSMISSION] = math.sqrt(ss)
    est[Estimate.SLOPE_1] = qs[2]
    est[Estimate.SLOPE_2] = qs[3]
    y[0] = qs[0] - (qs[2] * step)  # q_i at the final estimate, to first order in the last (tiny) step
    y[1] = qs[1] - (qs[3] * step)
    return 0


# --- controllers -------------------------------------------------------------------------------------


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


@njit(cache=True, inline="always")
def _reading(y, z, fill, j):
    """Actuator ``j``'s position for the law: the reading; when it is missing, the kinematic fill of the other
    encoder and the IMU at the IMU's samples (:func:`imu_fill`; ``fill[2]`` 1.0 then), or else the observer's
    own estimate (the observer then predicts without a correction)."""
    if not math.isnan(y[j]):
        return y[j]
    return z[j, 0] if (fill[2] == 0.0 or math.isnan(fill[j])) else fill[j]


@njit(cache=True, inline="always")
def _admit(ref, interaction, work):
    """Advance the admittance (:func:`rehabkit.control._kernels.admittance_step`) on the programme's row ``ref`` and
    the patient's torque the supervisor estimated the tick before; the row of ``work.interaction`` gets ``ref`` with
    the commanded angles (its layout: :data:`~rehabkit.mechanisms.ankle.closed_loop.INTERACTION_SIZE`). Returns
    False when bypassed (a stop's planned row, followed as given)."""
    inter, cmd = work.interaction, work.command
    row, st = inter[0:9], inter[9:30]
    admittance_step(interaction.admittance, st, work.memory, cmd, ref[Ref.PSI_X : Ref.PSI_Z + 1], work.phase[0],
                    inter[30:33])  # fmt: skip
    for c in range(row.shape[0]):
        row[c] = ref[c]
    if st[0] == 2.0:
        return False
    for i in range(3):
        row[Ref.PSI_X + i] = cmd[0, i]
    return True


@njit(cache=True, inline="always")
def interactive_row(ref, interaction, work):
    """Mode 1: the row the law follows, the programme's ``ref`` itself when passive; in an active mode the sliders
    of the admittance's commanded pose (:func:`_admit`; the programme's row if that pose cannot be assembled)."""
    if interaction.admittance.mode == 0:
        return ref
    row, cmd = work.interaction[0:9], work.command
    if _admit(ref, interaction, work):
        out = work.sliders
        if slider_motion_kernel(interaction.kin, cmd[0:1], cmd[1:2], cmd[2:3], out) < 0:
            for c in range(6):
                row[c] = out[0, c]
        else:
            for c in range(row.shape[0]):
                row[c] = ref[c]
    return row


@njit(cache=True, inline="always")
def locked_interactive_row(ref, interaction, work):
    """Mode 2 with psi_y locked: :func:`interactive_row` on the one DOF psi_z."""
    if interaction.admittance.mode == 0:
        return ref
    row, cmd = work.interaction[0:9], work.command
    if _admit(ref, interaction, work):
        out = work.sliders[0]
        th, th_d, th_dd = cmd[0, 2], cmd[1, 2], cmd[2, 2]
        if locked_slider_motion(interaction.kin, th, work.scratch, out):
            for j in range(2):
                row[j] = out[j]
                row[2 + j] = out[2 + j] * th_d
                row[4 + j] = out[2 + j] * th_dd + out[4 + j] * th_d * th_d
        else:
            for c in range(row.shape[0]):
                row[c] = ref[c]
    return row


@njit(cache=True, _nrt=False)
def backstepping_eso_controller(t, y, ref, params, work, u):
    """Per-actuator backstepping (6.23) with the ESO (6.27); the command is clamped to +-vmax.

    ``ref`` = (q1*, q2*, q1*', q2*', q1*'', q2*'', ...); in an active therapy mode the row of the admittance's pose
    instead (:func:`interactive_row`). A missing reading (NaN) is replaced by the
    observer's estimate: the observer predicts and the law acts on the prediction. Before the first
    valid readings the command stays as it was.
    """
    p = params
    ref = interactive_row(ref, p.interaction, work)
    z, started = work.z, work.started
    if started[0] == 0.0 and (math.isnan(y[0]) or math.isnan(y[1])):
        return
    _start_observers(z, started, y, ref)
    for j in range(2):
        yj = _reading(y, z, work.fill, j)
        v = backstepping_voltage(yj, z[j, 1], z[j, 2], ref[j], ref[2 + j], ref[4 + j], p.k1, p.k2, p.gain)
        u[j] = saturate(v, p.vmax)
        eso_step(z[j], p.ad, p.bd, yj, u[j])


@njit(cache=True, _nrt=False)
def locked_backstepping_eso_controller(t, y, ref, params, work, u):
    """Mode 2 with psi_y locked: the per-actuator law of :func:`backstepping_eso_controller`, with the
    commands projected onto the mechanism's one motion.

    The two actuators drive one DOF; a command component ``w`` with ``w . dq/dpsi_z = 0`` moves
    nothing and only presses the actuators against each other through the lock. The projection
    ``u <- s (s . u) / |s|^2`` (s = dq/dpsi_z at the sensor's estimate) removes it before saturation
    (which scales both commands, keeping their direction) and before the observers see the command.
    ``params.project`` = 0.0 disables the projection (the thesis's independent control, for comparison).
    A missing reading is replaced by the observer's estimate, as in :func:`backstepping_eso_controller`; in an
    active therapy mode the law follows the admittance's pose (:func:`locked_interactive_row`).
    """
    p = params.law
    ref = locked_interactive_row(ref, p.interaction, work)
    z, started = work.z, work.started
    if started[0] == 0.0 and (math.isnan(y[0]) or math.isnan(y[1])):
        return
    _start_observers(z, started, y, ref)
    for j in range(2):
        yj = _reading(y, z, work.fill, j)
        u[j] = backstepping_voltage(yj, z[j, 1], z[j, 2], ref[j], ref[2 + j], ref[4 + j], p.k1, p.k2, p.gain)
    if params.project != 0.0:
        s0, s1 = params.estimate[Estimate.SLOPE_1], params.estimate[Estimate.SLOPE_2]
        along = (s0 * u[0] + s1 * u[1]) / (s0 * s0 + s1 * s1)
        u[0] = along * s0
        u[1] = along * s1
    vmax = p.vmax
    peak = max(abs(u[0]), abs(u[1]))
    if peak > vmax:
        for j in range(2):
            u[j] = saturate(u[j] * (vmax / peak), vmax)
    for j in range(2):
        eso_step(z[j], p.ad, p.bd, _reading(y, z, work.fill, j), u[j])


# --- supervisors -------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _signal_checks(y, status, u, ref, params, work):
    """The checks of the readings and the command, common to both plants; ``StopReason.NONE`` or a stop.

    A missing or rejected reading (NaN) is counted, not stopped on: the run stops once a channel has
    been without a valid reading for more than ``params.reject_ticks`` ticks in a row (sensor-missing
    for a dropout, sensor-absurd for rejected jumps). The tracking error is checked on valid readings.
    A carriage commanded at ``params.stall_voltage`` or more, in one direction, ``params.stall_error`` or
    more from its reference, whose reading moves less than two counts over ``params.stall_ticks`` ticks
    has stalled (the error tells a seized carriage from one that static friction holds a few counts off
    its reference while the observer winds the command up).
    """
    invalid, sat_time, stall = work.invalid, work.sat_time, work.stall
    if not (math.isfinite(u[0]) and math.isfinite(u[1])):  # the controller's own state is broken
        return StopReason.STATE_INVALID
    for j in range(2):
        if math.isnan(y[j]):
            invalid[j] += 1.0
            if invalid[j] > params.reject_ticks:
                return StopReason.SENSOR_MISSING if status == 1 else StopReason.SENSOR_ABSURD
        else:
            invalid[j] = 0.0
            if abs(y[j] - ref[j]) > params.tracking_error:
                return StopReason.TRACKING_ERROR
            # stall: (ticks, the reading where it began, the command's sign)
            sign = 1.0 if u[j] > 0.0 else -1.0
            pushing = abs(u[j]) >= params.stall_voltage and abs(y[j] - ref[j]) >= params.stall_error
            if not pushing or sign != stall[j, 2] or abs(y[j] - stall[j, 1]) > params.stall_travel:
                stall[j, 0] = 0.0
                stall[j, 1] = y[j]
                stall[j, 2] = sign
            else:
                stall[j, 0] += 1.0
                if stall[j, 0] >= params.stall_ticks:
                    return StopReason.ACTUATOR_STALLED
    vmax = params.vmax
    if abs(u[0]) >= vmax * (1.0 - 1e-12) or abs(u[1]) >= vmax * (1.0 - 1e-12):
        sat_time[0] += params.dt
    else:
        sat_time[0] = 0.0
    if sat_time[0] >= params.saturation_time:
        return StopReason.VOLTAGE_SATURATED
    return StopReason.NONE


@njit(cache=True, inline="always")
def _imu_checks(a, b, pose_valid, y, aux, params, w):
    """The platform IMU's checks: its validity every tick (inline), the cross-check at its fresh samples
    (:func:`_imu_cross_check`).

    An IMU without a valid sample (none, or stuck) for more than ``params.reject_ticks`` ticks stops the run
    (imu-fault).
    """
    if params.imu.enabled == 0.0:
        return StopReason.NONE
    st = w.state
    if st[1] != 0.0:  # ImuState.STATUS
        st[5] += 1.0
        if st[5] > params.reject_ticks:
            return StopReason.IMU_FAULT
        return StopReason.NONE
    st[5] = 0.0
    if st[3] == 0.0:  # not a fresh estimate
        return StopReason.NONE
    return _imu_cross_check(a, b, pose_valid, y, aux, params.imu, params.pose_disagreement, w)


@njit(cache=True, _nrt=False)  # called, not inlined: inlined into each loop kernel it would multiply its compile time
def _imu_cross_check(a, b, pose_valid, y, aux, p, limit, w):
    """The IMU's cross-check at a fresh estimate, given the encoders' pose in the mode's angles ``(a, b)`` when
    ``pose_valid``; ``p`` the :class:`~rehabkit.mechanisms.ankle.platform_imu.PlatformImuParams`.

    The estimate's pose goes to aux, and with the encoders' pose the angle between the two orientations (aux
    ``IMU_DISAGREEMENT``) must stay within ``limit`` (pose-disagrees); the encoders' correction of the estimate
    about the vertical is left for the next sample. At a disagreement the encoder whose reading is further from
    the one the IMU and the other encoder give is distrusted from then on (``ImuState.DISTRUSTED``: a slipped
    coupling, a broken encoder): its reading becomes missing and the stop works on the fill.
    """
    r = w.rot
    if p.mode == 1:
        aux[Aux.PSI_X_IMU] = math.atan2(-r[1, 2], r[1, 1])
        aux[Aux.PSI_Y_IMU] = math.atan2(-r[2, 0], r[0, 0])
        aux[Aux.PSI_Z_IMU] = 0.0
    else:
        aux[Aux.PSI_X_IMU] = 0.0
        aux[Aux.PSI_Y_IMU] = math.atan2(r[0, 2], r[2, 2])
        aux[Aux.PSI_Z_IMU] = math.atan2(r[1, 0], r[1, 1])
    c = w.correction
    if not pose_valid:
        c[0] = c[1] = c[2] = 0.0
        return StopReason.NONE
    e = w.enc
    rotation_into(p.mode, a, b, e)
    angle = rotation_angle(e, r)
    aux[Aux.IMU_DISAGREEMENT] = angle
    for i in range(3):  # vee of the skew part of e r^T: the world-frame turn from the estimate to the encoders
        j, k = (i + 1) % 3, (i + 2) % 3
        m_kj = e[k, 0] * r[j, 0] + e[k, 1] * r[j, 1] + e[k, 2] * r[j, 2]
        m_jk = e[j, 0] * r[k, 0] + e[j, 1] * r[k, 1] + e[j, 2] * r[k, 2]
        c[i] = 0.5 * (m_kj - m_jk)
    if angle > limit:  # the encoder off the pose of the IMU and the other encoder is distrusted
        raw = w.raw  # the readings as they came (mode 2's projection mixes them)
        off0 = abs(raw[0] - _kinematic_slider(p, w, raw, 0))
        off1 = abs(raw[1] - _kinematic_slider(p, w, raw, 1))
        if math.isfinite(off0) and math.isfinite(off1):
            bad = 0 if off0 >= off1 else 1
            w.state[6] = bad + 1.0
            y[0] = raw[0]
            y[1] = raw[1]
            imu_fill(y, p, w)  # this tick's stop works on the fill already
        return StopReason.POSE_DISAGREES
    return StopReason.NONE


@njit(cache=True, inline="always")
def _band(value, edge, hard, bit, soft):
    """Enter ``value`` into the soft bands' tally ``soft`` (depth, mask): past ``edge``, its depth toward ``hard``."""
    if value > edge:
        depth = (value - edge) / (hard - edge)
        if depth > soft[0]:
            soft[0] = depth if depth < 1.0 else 1.0
        soft[1] = float(int(soft[1]) | bit)


@njit(cache=True, inline="always")
def _drive_limits(y, u, ref, params, work):
    """The hard limits of the carriages' speed and load, from the controller's observers; with soft bands, the
    tally of the speed's, the load's, the tracking error's and the voltage's (``work.soft``: depth, mask, the
    smoothed |u|).

    The load on carriage j is the observer's disturbance as a force, ``-(J_eq eta1 + alpha y2)/p``, from
    ``Phi = (-alpha q' - p xi)/J_eq`` of (6.8)-(6.9).
    """
    z = work.observers
    tally = work.soft
    for j in range(2):
        speed = abs(z[j, 1])
        load = abs(params.load_eta * z[j, 2] + params.load_speed * z[j, 1])
        if speed > params.speed_limit:
            return StopReason.SPEED_LIMIT
        if load > params.load_limit:
            return StopReason.INTERACTION_LOAD
        if params.soft_enabled != 0:
            _band(speed, params.soft_speed, params.speed_limit, 2, tally)
            _band(load, params.soft_load, params.load_limit, 16, tally)
            if not math.isnan(y[j]):
                _band(abs(y[j] - ref[j]), params.soft_tracking, params.tracking_error, 4, tally)
    if params.soft_enabled != 0:
        peak = max(abs(u[0]), abs(u[1]))
        tally[2] += (peak - tally[2]) * params.voltage_smoothing
        _band(tally[2], params.soft_voltage, params.vmax, 8, tally)
    return StopReason.NONE


@njit(cache=True, inline="always")
def _load_moving(total, d, est):
    """The load ``xi`` (N) under the observer's load ``total`` with the friction at its full value against a motion
    in direction ``d`` (+-1)."""
    s = total - d * est.friction
    if d * s >= 0.0:
        return s / (1.0 + est.raising)
    return s / (1.0 - est.lowering)


@njit(cache=True, inline="always")
def step_torque_observer(y, u, est, obs):
    """Advance each carriage's estimation observer ``obs`` (2, 4: x1, x2, d and a started flag) over the period with
    the reading ``y[j]`` (its own prediction when the reading is missing) and the command ``u[j]`` held
    (:func:`rehabkit.control.observers.discretize_disturbance_observer`)."""
    for j in range(2):
        z = obs[j]
        if z[3] == 0.0:
            if math.isnan(y[j]):
                continue
            z[0] = y[j]  # at rest at the first reading: the load balances the command
            z[1] = 0.0
            z[2] = -est.input_gain * u[j]
            z[3] = 1.0
        reading = z[0] if math.isnan(y[j]) else y[j]
        command = u[j] if u[2 + j] == 0.0 else 0.0  # braking or coasting: no drive voltage
        observer3_step(z, est.ad, est.bd, reading, command)


@njit(cache=True, inline="always")
def _trail_moves(y, trail, est):
    """Record the readings ``y`` in the ring ``trail`` (2, n + 1; the last column of row 0 counts the ticks) and
    return each carriage's travel over the last ``n`` ticks (NaN until there are ``n``)."""
    n = trail.shape[1] - 1
    k = int(trail[0, n])
    slot = k % n
    d0 = y[0] - trail[0, slot] if k >= n else np.nan
    d1 = y[1] - trail[1, slot] if k >= n else np.nan
    trail[0, slot] = y[0]
    trail[1, slot] = y[1]
    trail[0, n] = k + 1.0
    return d0, d1


@njit(cache=True, inline="always")
def carriage_load_estimate(z, j, est, held, travel):
    """Carriage ``j``'s load ``xi`` (N) from its estimation observer ``z[j]``; ``held[j]`` is the estimate of the tick
    before and the ticks the carriage has moved in a row, ``travel`` its encoder's travel over the last
    :data:`~rehabkit.mechanisms.ankle.interaction.TRAIL_TICKS`. The readable form is
    :func:`rehabkit.mechanisms.ankle.interaction.carriage_loads_from_observer`."""
    v = z[j, 1]
    total = -(est.load_eta * z[j, 2] + est.load_speed * v)
    d = 1.0 if travel >= est.trail_travel else (-1.0 if travel <= -est.trail_travel else 0.0)
    held[j, 1] = held[j, 1] + 1.0 if d != 0.0 else 0.0
    if d != 0.0 and held[j, 1] > est.settle_ticks:
        xi = _load_moving(total, d, est)
    else:  # sticking, or just broken away (the observer still settling): within the band static friction allows
        a, b = _load_moving(total, 1.0, est), _load_moving(total, -1.0, est)
        lo, hi = min(a, b), max(a, b)
        xi = held[j, 0]
        if math.isnan(xi):
            xi = 0.5 * (lo + hi)
        xi = min(hi, max(lo, xi))
    held[j, 0] = xi
    return xi


@njit(cache=True, _nrt=False, inline="always")  # inlined: called, its arguments' copies cost 15 % of a tick
def estimate_patient_torque(y, pts, psi, z, kin, est, held, trail, aux):
    """Mode 1: the patient's torque on (psi_x, psi_y) from the observers ``z`` at the pose ``psi`` (points ``pts``)
    the encoders ``y`` give, into ``aux`` (:mod:`rehabkit.mechanisms.ankle.interaction`)."""
    a0, a1, a2, b0, b1, b2, _, _, _, u02, u12 = _moment_columns(pts, y, kin)
    d0, d1 = _trail_moves(y, trail, est)
    f1 = carriage_load_estimate(z, 0, est, held, d0) / u02
    f2 = carriage_load_estimate(z, 1, est, held, d1) / u12
    w0, w1, w2 = weight_moment(est.load, pts)
    m0 = -(f1 * a0 + f2 * b0 + w0)
    m1 = -(f1 * a1 + f2 * b1 + w1)
    m2 = -(f1 * a2 + f2 * b2 + w2)
    aux[Aux.PATIENT_X_ESTIMATED] = m0 * math.cos(psi[1]) - m2 * math.sin(psi[1])
    aux[Aux.PATIENT_Y_ESTIMATED] = m1
    aux[Aux.PATIENT_Z_ESTIMATED] = 0.0


@njit(cache=True, inline="always")
def locked_estimate_patient_torque(y, est_pose, z, params, held, trail, aux):
    """Mode 2 with psi_y locked: ``tau_z = -sum(xi_i dq_i/dpsi_z) - M_z`` at the sensor's estimate, into ``aux``."""
    est = params.estimator
    th = est_pose[Estimate.LAST]
    d0, d1 = _trail_moves(y, trail, est)
    xi0 = carriage_load_estimate(z, 0, est, held, d0)
    xi1 = carriage_load_estimate(z, 1, est, held, d1)
    mz = _locked_load_moment(th, est.cog, est.load.m5, est.load.gravity)
    aux[Aux.PATIENT_X_ESTIMATED] = 0.0
    aux[Aux.PATIENT_Y_ESTIMATED] = 0.0
    aux[Aux.PATIENT_Z_ESTIMATED] = -(xi0 * est_pose[Estimate.SLOPE_1] + xi1 * est_pose[Estimate.SLOPE_2]) - mz


@njit(cache=True, inline="always")
def _torque_limits(aux, params, tally):
    """INTERACTION_TORQUE when the estimated patient torque on an angle is beyond the patient's hard limit; the
    soft band's tally."""
    est = params.estimator
    for i in range(3):
        tau = abs(aux[Aux.PATIENT_X_ESTIMATED + i])
        if tau > est.torque_limit:
            return StopReason.INTERACTION_TORQUE
        if params.soft_enabled != 0:
            _band(tau, est.soft_torque, est.torque_limit, 32, tally)
    return StopReason.NONE


@njit(cache=True, inline="always")
def _range_limits(psi, params, tally):
    """JOINT_LIMIT when the estimated pose ``psi`` is beyond the hard range of motion; the soft band's tally."""
    for i in range(3):
        if psi[i] > params.rom_upper[i] or psi[i] < params.rom_lower[i]:
            return StopReason.JOINT_LIMIT
        if params.soft_enabled != 0 and params.rom_margin != math.inf:
            hi, lo = params.rom_upper[i], params.rom_lower[i]
            _band(psi[i], hi - params.rom_margin, hi, 1, tally)
            _band(-psi[i], -lo - params.rom_margin, -lo, 1, tally)
    return StopReason.NONE


@njit(cache=True, inline="always")
def _set_rate(aux, params, work):
    """Record this tick's rate and soft bands in ``aux``, and set the programme's rate for the next tick.

    The rate's target is ``1 - (1 - min_rate) depth`` (depth: how far the deepest active band is toward its
    hard limit, 0 to 1); kappa falls toward it by at most ``params.rate_fall`` per tick and recovers toward it
    with the time constant of ``params.rate_rise`` (a rate within :data:`RATE_SNAP` of its target is the target).
    """
    phase, tally = work.phase, work.soft
    kappa = phase[1]
    aux[Aux.REFERENCE_RATE] = kappa
    aux[Aux.SOFT_LIMITS] = tally[1]
    if params.soft_enabled == 0:
        return
    target = 1.0 - (1.0 - params.min_rate) * tally[0]
    if target < kappa:
        kappa = max(target, kappa - params.rate_fall)
    else:
        kappa += (target - kappa) * params.rate_rise
        if target - kappa < 1e-3:  # closer than RATE_SNAP: the target
            kappa = target
    phase[1] = kappa
    tally[0] = 0.0
    tally[1] = 0.0


@njit(cache=True, inline="always")
def _last_checks(a, b, pose_valid, y, u, ref, aux, params, work):
    """The checks after the pose: the IMU's cross-check first (it names the faulty encoder, where the observer's
    load and speed would only show the false step's effect), then the carriages' speed and load; then the
    programme's rate for this tick."""
    reason = _imu_checks(a, b, pose_valid, y, aux, params, work.imu)
    if reason != StopReason.NONE:
        return reason
    reason = _drive_limits(y, u, ref, params, work)
    if reason != StopReason.NONE:
        return reason
    reason = _torque_limits(aux, params, work.soft)
    if reason != StopReason.NONE:
        return reason
    _set_rate(aux, params, work)
    return StopReason.NONE


@njit(cache=True, _nrt=False, inline="always")
def ankle_supervisor(t, y, status, u, ref, aux, params, work):
    """Stop reasons (:class:`~rehabkit.sim.safety.StopReason`): the common checks; the pose estimated from the
    encoders (written to aux) must be solvable, away from the type-2 singularity and within the range of motion;
    then :func:`_last_checks`: the IMU's cross-check, the carriages' speed and load. Inside a soft band the
    programme's rate is lowered. The patient's torque is estimated at the pose (:func:`estimate_patient_torque`).
    In an active therapy mode the row checked is the one the controller followed (:func:`_interaction_begin`)."""
    ref = _interaction_begin(ref, aux, params, work)
    reason = _ankle_checks(t, y, status, u, ref, aux, params, work)
    _interaction_end(aux, params, work)
    return reason


@njit(cache=True, inline="always")
def _interaction_begin(ref, aux, params, work):
    """The row the controller followed (``ref`` itself in the passive mode) and, into ``aux``, its angles and the
    assistance the admittance applied."""
    inter = work.interaction
    if params.interactive != 0:
        ref = inter[0:9]
    for i in range(3):
        aux[Aux.PSI_X_COMMANDED + i] = ref[Ref.PSI_X + i]
        aux[Aux.ASSISTANCE_X + i] = inter[20 + i]
    return ref


@njit(cache=True, inline="always")
def _interaction_end(aux, params, work):
    """Hand the patient's estimated torque to the controller's admittance (read at the next tick); while a carriage
    is breaking away (the observer's load in its transient), the last torque handed is kept."""
    if params.interactive != 0:
        settle = params.estimator.settle_ticks
        for j in range(2):
            ticks = work.loads[j, 1]
            if ticks > 0.0 and ticks <= settle:
                return
        for i in range(3):
            work.interaction[30 + i] = aux[Aux.PATIENT_X_ESTIMATED + i]


@njit(cache=True, inline="always")
def _ankle_checks(t, y, status, u, ref, aux, params, work):
    """The checks of :func:`ankle_supervisor`."""
    step_torque_observer(y, u, params.estimator, work.torque_observer)
    reason = _signal_checks(y, status, u, ref, params, work)
    if reason != StopReason.NONE:
        return reason
    if math.isnan(y[0]) or math.isnan(y[1]):  # a reading being bridged: no pose this tick
        return _last_checks(0.0, 0.0, False, y, u, ref, aux, params, work)
    if track_pose(params.kin, y, work.history, work.psi, work.pts) < 0:
        return StopReason.POSE_UNSOLVABLE
    for i in range(3):
        aux[Aux.PSI_X_ESTIMATED + i] = work.psi[i]
    det = det_a_of_pose(work.pts, y, params.kin) / params.det_scale
    aux[Aux.DET_A_ESTIMATED] = det
    estimate_patient_torque(y, work.pts, work.psi, work.torque_observer, params.kin, params.estimator, work.loads,
                            work.trail, aux)  # fmt: skip
    if abs(det) < params.det_limit:
        return StopReason.NEAR_SINGULARITY
    reason = _range_limits(work.psi, params, work.soft)
    if reason != StopReason.NONE:
        return reason
    return _last_checks(work.psi[0], work.psi[1], True, y, u, ref, aux, params, work)


@njit(cache=True, _nrt=False, inline="always")
def locked_supervisor(t, y, status, u, ref, aux, params, work):
    """The supervisor of mode 2 with psi_y locked, on the readings of :func:`locked_encoder_sensor`.

    Sensor status 2 (encoders that disagree about the rigid mechanism) is absurd, 3 unsolvable; then
    the common checks; then the transmission |dq/dpsi_z| relative to home below the ``det_limit`` is
    near a singularity, and psi_z beyond the range of motion at the joint limit. Writes (0, 0, psi_z) and the
    transmission to aux. Inside a soft band the programme's rate is lowered (as :func:`ankle_supervisor`). In an
    active therapy mode the row checked is the one the controller followed.
    """
    ref = _interaction_begin(ref, aux, params, work)
    reason = _locked_checks(t, y, status, u, ref, aux, params, work)
    _interaction_end(aux, params, work)
    return reason


@njit(cache=True, inline="always")
def _locked_checks(t, y, status, u, ref, aux, params, work):
    """The checks of :func:`locked_supervisor`."""
    step_torque_observer(y, u, params.estimator, work.torque_observer)
    if status == 2:
        return StopReason.SENSOR_ABSURD
    if status == 3:
        return StopReason.POSE_UNSOLVABLE
    reason = _signal_checks(y, status, u, ref, params, work)
    if reason != StopReason.NONE:
        return reason
    if status != 0:
        return _last_checks(0.0, 0.0, False, y, u, ref, aux, params, work)
    est = work.estimate
    aux[Aux.PSI_X_ESTIMATED] = 0.0
    aux[Aux.PSI_Y_ESTIMATED] = 0.0
    aux[Aux.PSI_Z_ESTIMATED] = est[Estimate.LAST]
    aux[Aux.DET_A_ESTIMATED] = est[Estimate.TRANSMISSION] / params.det_scale
    locked_estimate_patient_torque(y, est, work.torque_observer, params, work.loads, work.trail, aux)
    if aux[Aux.DET_A_ESTIMATED] < params.det_limit:
        return StopReason.NEAR_SINGULARITY
    psi = work.soft[3:6]
    psi[0] = 0.0
    psi[1] = 0.0
    psi[2] = est[Estimate.LAST]
    reason = _range_limits(psi, params, work.soft)
    if reason != StopReason.NONE:
        return reason
    return _last_checks(0.0, est[Estimate.LAST], True, y, u, ref, aux, params, work)


# --- stoppers: bringing the drive to rest (sim.safety.StopCategory) ------------------------------------


@njit(cache=True, inline="always")
def _brake(u, j):
    u[j] = 0.0
    u[2 + j] = 1.0  # BridgeMode.BRAKE


@njit(cache=True, inline="always")
def _at_rest(z, params):
    return abs(z[0, 1]) < params.rest_speed and abs(z[1, 1]) < params.rest_speed


@njit(cache=True, inline="always")
def _still(y, params, work):
    """Count the ticks both readings have stayed within half a count (``phase[2]``); False with a reading missing."""
    phase, last = work.phase, work.last
    moved = False
    valid = True
    for j in range(2):
        if math.isnan(y[j]):
            valid = False
            continue
        if math.isnan(last[j]) or abs(y[j] - last[j]) > params.still_tolerance:  # half a count (mode 2's wobble)
            moved = True
            last[j] = y[j]
    phase[2] = 0.0 if (moved or not valid) else phase[2] + 1.0
    return valid


@njit(cache=True, inline="always")
def _braked(y, category, params, work, u):
    """Both bridges braking; 1 once both readings have not moved for ``params.still_ticks``, at least
    ``params.brake_ticks`` after the brake.

    Standstill is monitored: if a carriage creeps more than ``params.creep`` (five counts) after twice
    ``params.brake_ticks``, or the carriages are not still after ``params.max_brake_ticks`` (a load that
    back-drives the screw through the shorted motor: the frictionless screw of the thesis's model, or a
    heavy load at an extreme pose), the drive holds them under control again where they are then
    (``phase[3]``), unless the stop is of category 0 (its power stays off) or a reading is missing (there
    is nothing to hold on); such a stop is complete after ``params.max_brake_ticks``.
    """
    phase = work.phase
    _brake(u, 0)
    _brake(u, 1)
    phase[1] += 1.0
    valid = _still(y, params, work)
    if phase[1] == 2.0 * params.brake_ticks:  # braked long enough to have stopped: from here on it must not creep
        phase[4] = y[0]
        phase[5] = y[1]
    if phase[1] >= params.brake_ticks and phase[2] >= params.still_ticks:
        return 1
    creeping = False
    if phase[1] > 2.0 * params.brake_ticks:
        for j in range(2):
            if not (math.isnan(y[j]) or math.isnan(phase[4 + j])) and abs(y[j] - phase[4 + j]) > params.creep:
                creeping = True
    if phase[1] < params.max_brake_ticks and not creeping:
        return 0
    if category == 0 or not valid:
        return 1 if phase[1] >= params.max_brake_ticks else 0
    phase[3] = 1.0  # the brake does not hold: hold under control where the carriages are
    phase[4] = y[0]
    phase[5] = y[1]
    phase[0] = 0.0
    phase[2] = 0.0
    work.control.started[0] = 0.0  # the observers restart from the readings
    return 0


@njit(cache=True, inline="always")
def _faded(state):
    """Whether an active mode's admittance (its state, :class:`~rehabkit.control.admittance.AdmittanceState`) is back
    at its anchor and at rest (always, passive): a completion waits for it."""
    for i in range(3):
        if abs(state[1 + i]) > 2e-4 or abs(state[4 + i]) > 2e-3:  # 0.01 deg, 0.1 deg/s
            return False
    return True


@njit(cache=True, inline="always")
def _hold(controller, t, y, ref, params, work, u):
    """Hold both carriages under control where the brake let them go (``phase[4:6]``); 1 once the readings
    have been still for ``params.still_ticks`` (the power on: the drive holds the platform)."""
    row, phase = work.row, work.phase
    for j in range(2):
        row[j] = phase[4 + j]
        row[2 + j] = 0.0
        row[4 + j] = 0.0
    for i in range(6, row.shape[0]):
        row[i] = ref[i]
    controller(t, y, row, params.law, work.control, u)
    u[2] = 0.0
    u[3] = 0.0
    _still(y, params, work)
    return 1 if work.control.started[0] != 0.0 and phase[2] >= params.still_ticks else 0


@njit(cache=True, inline="always")
def _stop(controller, t, y, ref, category, elapsed, params, work, u):
    """The ankle's stopper (see :func:`ankle_stop`), for the controller function ``controller``."""
    z = work.control.z
    phase = work.phase  # ticks at rest, ticks braked, ticks still, holding, where the brake began (2)
    if elapsed == 0:
        for i in range(4):
            phase[i] = 0.0
    if phase[3] != 0.0:  # the brake did not hold
        return _hold(controller, t, y, ref, params, work, u)
    if category == 0 or elapsed >= params.max_ticks or phase[1] > 0.0:  # braking
        return _braked(y, category, params, work, u)
    started = work.control.started[0] != 0.0
    if category == 3:  # completion: the controller holds the last reference row
        controller(t, y, ref, params.law, work.control, u)
        u[2] = 0.0
        u[3] = 0.0
        rest = started and _at_rest(z, params) and _faded(work.control.interaction[9:30])
    else:
        plan, row = work.plan, work.row
        if elapsed == 0:  # decelerate each carriage from where the observer has it, at params.deceleration
            for j in range(2):
                fill = work.control.fill
                if started and not math.isnan(y[j]):  # the observer's position at the reading: a reading that
                    z[j, 0] = y[j]  # stepped (a slipped coupling, on the other carriage) must not drive the stop
                elif started and int(fill[3]) - 1 == j and not math.isnan(fill[j]):  # the distrusted carriage:
                    z[j, 0] = fill[j]  # its observer absorbed the false step; it starts over at the fill, at the
                    z[j, 1] = ref[2 + j]  # speed it tracked until then, its disturbance to be learnt again
                    z[j, 2] = 0.0
                    z[j, 3] = 0.0
                plan[j, 0] = _reading(y, z, work.control.fill, j) if started else ref[j]
                plan[j, 1] = z[j, 1] if started else 0.0
                plan[j, 2] = abs(plan[j, 1]) / params.deceleration
        tau = elapsed * params.dt
        planned = True
        for j in range(2):
            q0, v0, t_stop = plan[j, 0], plan[j, 1], plan[j, 2]
            sign = 1.0 if v0 > 0.0 else -1.0
            if tau < t_stop:
                row[j] = q0 + v0 * tau - 0.5 * sign * params.deceleration * tau * tau
                row[2 + j] = v0 - sign * params.deceleration * tau
                row[4 + j] = -sign * params.deceleration
                planned = False
            else:
                row[j] = q0 + 0.5 * v0 * t_stop
                row[2 + j] = 0.0
                row[4 + j] = 0.0
        for i in range(6, row.shape[0]):
            row[i] = ref[i]
        if started:
            controller(t, y, row, params.law, work.control, u)
        for j in range(2):
            u[2 + j] = 0.0  # BridgeMode.DRIVE
            if tau >= plan[j, 2] and math.isnan(y[j]) and math.isnan(work.control.fill[j]):  # a carriage
                _brake(u, j)  # without a reading or a fill, decelerated on its observer's prediction, brakes once
                # its own deceleration is done
        rest = planned and started and _at_rest(z, params)
    phase[0] = phase[0] + 1.0 if rest else 0.0
    if phase[0] < params.settle_ticks:
        return 0
    if category == 2:  # held under control: the pause is complete
        return 1
    return _braked(y, category, params, work, u)  # at standstill: power removed, the bridges braking


@njit(cache=True, _nrt=False)
def ankle_stop(t, y, status, ref, category, elapsed, params, work, u):
    """The ankle robot's stopper (mode 1): bring the drive to rest as the stop's category asks.

    Category 0: both bridges brake at once (dynamic braking). Category 1: each carriage decelerates at
    ``params.deceleration`` from the observer's position and speed to standstill under the closed loop
    (a carriage without a valid reading on its observer's prediction, dead reckoning for the few tens of
    milliseconds of the deceleration, and then it brakes), until both observers read below ``params.rest_speed``
    for ``params.settle_ticks``; then the bridges brake. Category 2: the same deceleration, then the
    position held under control. Completion: the controller holds the programme's last row until at
    rest, then the bridges brake. A stop not at rest after ``params.max_ticks`` brakes (category 0).
    Braking is complete once both readings have not changed for ``params.still_ticks`` ticks (at least
    ``params.brake_ticks`` after the brake; with a reading missing, after ``params.max_brake_ticks``).
    Standstill is monitored while braking (:func:`_braked`): if a carriage creeps after the brake, or the
    carriages are not still after ``params.max_brake_ticks`` (a load back-driving the screw: the
    frictionless screw of the thesis's model, or a heavy load at an extreme pose), the drive holds the
    position under control again instead (not after a category-0 stop). Returns 1 when the drive is at
    rest. In an active therapy mode the completion returns the admittance to the programme's last pose
    (:data:`~rehabkit.control.admittance.FADE`) and the planned decelerations bypass it.
    """
    if params.law.interaction.admittance.mode != 0:
        _stop_admittance(category, work)
    return _stop(backstepping_eso_controller, t, y, ref, category, elapsed, params, work, u)


@njit(cache=True, inline="always")
def _stop_admittance(category, work):
    """A completion that has not braked fades the admittance out; every other stop's rows bypass it."""
    fade = category == 3 and work.phase[1] == 0.0 and work.phase[3] == 0.0
    work.control.interaction[9] = 1.0 if fade else 2.0


@njit(cache=True, _nrt=False)
def locked_ankle_stop(t, y, status, ref, category, elapsed, params, work, u):
    """The stopper of mode 2 with psi_y locked: :func:`ankle_stop` with the locked controller."""
    if params.law.law.interaction.admittance.mode != 0:
        _stop_admittance(category, work)
    return _stop(locked_backstepping_eso_controller, t, y, ref, category, elapsed, params, work, u)


# --- loop kernels: the components bound, cached ---------------------------------------------------------


@njit(cache=True, _nrt=False, nogil=True)
def advance_mode_1(model, data, ticks):
    """The mode-1 loop on the analytic plant (see :func:`rehabkit.sim._loop_kernels.advance`)."""
    return advance(plant_step, encoder_sensor, backstepping_eso_controller, ankle_supervisor, ankle_stop, model, data,
                   ticks)  # fmt: skip


@njit(cache=True, _nrt=False, nogil=True)
def advance_mode_2_locked(model, data, ticks):
    """The loop of mode 2 as built (psi_y locked) on the analytic one-DOF plant."""
    return advance(locked_plant_step, locked_encoder_sensor, locked_backstepping_eso_controller, locked_supervisor,
                   locked_ankle_stop, model, data, ticks)  # fmt: skip
