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

from rehabkit.control._kernels import backstepping_voltage, eso_step, saturate
from rehabkit.core._kernels import cross3
from rehabkit.mechanisms.ankle._kinematics_kernels import locked_slider_motion, newton_kernel
from rehabkit.mechanisms.ankle.signals import Aux, Estimate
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
    "advance_mode_1",
    "advance_mode_2_locked",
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
def platform_load(kin, load, pts, psi, q, xi):
    """Carriage loads ``xi`` (2,) for platform points ``pts`` (2, 3) and angles ``psi``; returns det A (m^3).

    ``load`` is a :class:`~rehabkit.mechanisms.ankle.plant.PlatformLoad`. The platform's moment balance
    about O, ``[B1 x u1 | B2 x u2 | n] (f1, f2, tau_c) = -(M_P(psi_x) x_hat + G5 x W5)``, solved by
    Cramer's rule, gives the rod forces and ``xi_i = f_i u_iz``; ``det A`` is the determinant of the
    moment block ``[B1 x u1; B2 x u2; s x c j]`` of (4.44). The readable form is
    :func:`rehabkit.mechanisms.ankle.plant.carriage_loads`.
    """
    a0, a1, a2, b0, b1, b2, s0, s1, s2, u02, u12 = _moment_columns(pts, q, kin)
    n0, n1, n2 = cross3(0.0, 1.0, 0.0, s0, s1, s2)
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    # load moment about O: passive torque along X and the platform's weight at G5 = R g5, where
    # g5 = g5_local[0] b1 + g5_local[1] b2 + g5_local[2] (b1 x b2) in the home points' basis, so
    # that R g5 follows from the rotated points without trigonometry
    g5_local, m5, gravity = load.g5_local, load.m5, load.gravity
    cx, cy, cz = cross3(pts[0, 0], pts[0, 1], pts[0, 2], pts[1, 0], pts[1, 1], pts[1, 2])
    gx = g5_local[0] * pts[0, 0] + g5_local[1] * pts[1, 0] + g5_local[2] * cx
    gy = g5_local[0] * pts[0, 1] + g5_local[1] * pts[1, 1] + g5_local[2] * cy
    gz = g5_local[0] * pts[0, 2] + g5_local[1] * pts[1, 2] + g5_local[2] * cz
    w0, w1, w2 = cross3(gx, gy, gz, m5 * gravity[0], m5 * gravity[1], m5 * gravity[2])
    r0, r1, r2 = -(load.passive * passive_torque_value(load.mp_coeffs, psi[0]) + w0), -w1, -w2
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


# --- mode 1 (and unlocked mode 2): the two actuators with the platform's loads held over a period ---


@njit(cache=True, _nrt=False, inline="always")
def plant_output(x, params, work, aux):
    """Platform pose and carriage loads of the state ``x``: fills ``aux`` (pose, loads, det A, FK flag) and
    the held load in ``work.xi``."""
    kin = params.kin
    xi = work.xi
    q = x[:2]
    if track_pose(kin, q, work.history, work.psi, work.pts) < 0:
        aux[Aux.FK_FAILED] = 1.0
        xi[0] = 0.0
        xi[1] = 0.0
    else:
        aux[Aux.FK_FAILED] = 0.0
        for i in range(3):
            aux[Aux.PSI_X + i] = work.psi[i]
        det = platform_load(kin, params.load, work.pts, work.psi, q, xi)
        aux[Aux.DET_A] = det / params.det_scale
    aux[Aux.LOAD_1] = xi[0]
    aux[Aux.LOAD_2] = xi[1]


@njit(cache=True, _nrt=False)
def plant_step(t, dt, x, u, params, work, aux):
    """Advance the two actuators over ``dt`` with the voltages ``u`` and the loads held, then update the outputs.

    Each actuator follows (6.8), ``q'' = -(alpha/J_eq) q' - (p/J_eq) xi + (beta/J_eq) u``, integrated
    exactly over the period (``params.zoh``); a seized actuator (``t >= params.stall_time``) keeps its
    carriage where it is.
    """
    xi = work.xi
    for j in range(2):
        if t >= params.stall_time[j]:  # a seized actuator: the carriage stays where it is
            x[2 + j] = 0.0
            continue
        drive = params.gain_u[j] * u[j] - params.gain_xi[j] * xi[j]
        x[j], x[2 + j] = actuator_zoh_step(x[j], x[2 + j], params.zoh[j], drive)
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
        return
    aux[Aux.FK_FAILED] = 0.0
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


@njit(cache=True, _nrt=False)
def locked_plant_start(x, params, work, aux):
    """Before the first step: the outputs, and the least-squares static split of the load (a plant at rest)."""
    qs, xi = work.qs, work.xi
    locked_plant_output(x, params, work, aux)
    mz = _locked_load_moment(work.motion[0], params.cog, params.m5, params.gravity)
    ss = qs[2] * qs[2] + qs[3] * qs[3]
    for j in range(2):
        xi[j] = -mz * qs[2 + j] / ss
    aux[Aux.LOAD_1] = xi[0]
    aux[Aux.LOAD_2] = xi[1]


@njit(cache=True, _nrt=False)
def locked_plant_step(t, dt, x, u, params, work, aux):
    """One period of the locked mode-2 plant (see the block comment above) with the voltages ``u`` held.

    ``aux`` loads are those over the period just simulated (at its start); ``aux[Aux.DET_A]`` is the
    transmission |dq/dpsi_z| relative to home. A seized actuator stops the whole platform.
    """
    gain_u, gain_xi, rate, stall_time = params.gain_u, params.gain_xi, params.rate, params.stall_time
    motion, qs, xi = work.motion, work.qs, work.xi
    th, om = motion[0], motion[1]
    if t >= stall_time[0] or t >= stall_time[1]:
        motion[1] = 0.0
    else:
        meff = 0.0
        ceff = 0.0
        force = 0.0
        curv = 0.0
        for j in range(2):
            s, k, m = qs[2 + j], qs[4 + j], 1.0 / gain_xi[j]
            meff += m * s * s
            ceff += rate[j] * m * s * s
            force += s * gain_u[j] * u[j] * m
            curv += m * s * k
        lam = ceff / meff
        drive = (force + _locked_load_moment(th, params.cog, params.m5, params.gravity) - curv * om * om) / meff
        acc = drive - lam * om
        for j in range(2):
            qdd = qs[2 + j] * acc + qs[4 + j] * om * om
            xi[j] = (gain_u[j] * u[j] - qdd - rate[j] * qs[2 + j] * om) / gain_xi[j]
        if lam * dt < 1e-9:
            e, f, g = 1.0, dt, 0.5 * dt * dt
        else:
            e = math.exp(-lam * dt)
            f = (1.0 - e) / lam
            g = (dt - f) / lam
        motion[0] = th + f * om + g * drive
        motion[1] = e * om + f * drive
    locked_plant_output(x, params, work, aux)


# --- sensors -----------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _encoder_readings(t, x, enc, y):
    """Quantised slider positions; a dropped encoder reads NaN (status 1); a spike adds its size once."""
    status = 0
    for j in range(2):
        if t >= enc.dropout_time[j]:
            y[j] = np.nan
            status = 1
        else:
            y[j] = np.round(x[j] * enc.counts) / enc.counts
            if abs(t - enc.spike_time[j]) < 0.5 * enc.dt:
                y[j] += enc.spike_size
    return status


@njit(cache=True, _nrt=False)
def encoder_sensor(t, x, params, work, y):
    """The two encoders (150 counts/mm): quantised slider positions; status 1 when a reading is missing."""
    return _encoder_readings(t, x, params, y)


@njit(cache=True, _nrt=False)
def locked_encoder_sensor(t, x, params, work, y):
    """Mode 2 with psi_y locked: both encoders, projected onto the one-DOF mechanism.

    The quantised readings of :func:`encoder_sensor` give psi_z by least squares (Gauss-Newton on
    ``q_i(psi_z) = y_i``, seeded by extrapolating the last two estimates), and the readings become
    ``q_i(psi_z)``. Without the projection the two per-actuator controllers see quantisation errors
    that no motion of the rigid mechanism can remove (at home both sliders read the same offset while
    psi_z moves them oppositely), and their observers wind the actuators up against each other.
    Status: 0 valid, 1 a reading missing, 2 readings that no psi_z explains to within the limit
    (the encoders disagree about the rigid mechanism), 3 no psi_z found. ``work.estimate``
    (:class:`~rehabkit.mechanisms.ankle.signals.Estimate`) is shared with
    :func:`locked_backstepping_eso_controller` and :func:`locked_supervisor`.
    """
    status = _encoder_readings(t, x, params.encoder, y)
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


@njit(cache=True, _nrt=False)
def backstepping_eso_controller(t, y, ref, params, work, u):
    """Per-actuator backstepping (6.23) with the ESO (6.27); the command is clamped to +-vmax.

    ``ref`` = (q1*, q2*, q1*', q2*', q1*'', q2*'', ...). A missing reading (NaN) leaves the command
    and the observers as they were.
    """
    p = params
    z, started = work.z, work.started
    if math.isnan(y[0]) or math.isnan(y[1]):
        return
    _start_observers(z, started, y, ref)
    for j in range(2):
        v = backstepping_voltage(y[j], z[j, 1], z[j, 2], ref[j], ref[2 + j], ref[4 + j], p.k1, p.k2, p.gain)
        u[j] = saturate(v, p.vmax)
        eso_step(z[j], p.ad, p.bd, y[j], u[j])


@njit(cache=True, _nrt=False)
def locked_backstepping_eso_controller(t, y, ref, params, work, u):
    """Mode 2 with psi_y locked: the per-actuator law of :func:`backstepping_eso_controller`, with the
    commands projected onto the mechanism's one motion.

    The two actuators drive one DOF; a command component ``w`` with ``w . dq/dpsi_z = 0`` moves
    nothing and only presses the actuators against each other through the lock. The projection
    ``u <- s (s . u) / |s|^2`` (s = dq/dpsi_z at the sensor's estimate) removes it before saturation
    (which scales both commands, keeping their direction) and before the observers see the command.
    ``params.project`` = 0.0 disables the projection (the thesis's independent control, for comparison).
    """
    p = params.law
    z, started = work.z, work.started
    if math.isnan(y[0]) or math.isnan(y[1]):
        return
    _start_observers(z, started, y, ref)
    for j in range(2):
        u[j] = backstepping_voltage(y[j], z[j, 1], z[j, 2], ref[j], ref[2 + j], ref[4 + j], p.k1, p.k2, p.gain)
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
        eso_step(z[j], p.ad, p.bd, y[j], u[j])


# --- supervisors -------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def _signal_checks(y, status, u, ref, params, work):
    """The checks of the readings and the command, common to both plants; ``StopReason.NONE`` or a stop."""
    prev, sat_time, started = work.prev, work.sat_time, work.started
    if status != 0 or math.isnan(y[0]) or math.isnan(y[1]):
        return StopReason.SENSOR_MISSING
    if started[0] != 0.0 and max(abs(y[0] - prev[0]), abs(y[1] - prev[1])) > params.sensor_jump:
        return StopReason.SENSOR_ABSURD
    started[0] = 1.0
    prev[0] = y[0]
    prev[1] = y[1]
    if max(abs(y[0] - ref[0]), abs(y[1] - ref[1])) > params.tracking_error:
        return StopReason.TRACKING_ERROR
    vmax = params.vmax
    if abs(u[0]) >= vmax * (1.0 - 1e-12) or abs(u[1]) >= vmax * (1.0 - 1e-12):
        sat_time[0] += params.dt
    else:
        sat_time[0] = 0.0
    if sat_time[0] >= params.saturation_time:
        return StopReason.VOLTAGE_SATURATED
    return StopReason.NONE


@njit(cache=True, _nrt=False)
def ankle_supervisor(t, y, status, u, ref, aux, params, work):
    """Stop reasons (:class:`~rehabkit.sim.safety.StopReason`): the common checks, then the pose estimated
    from the encoders (written to aux) must be solvable and away from the type-2 singularity."""
    reason = _signal_checks(y, status, u, ref, params, work)
    if reason != StopReason.NONE:
        return reason
    if track_pose(params.kin, y, work.history, work.psi, work.pts) < 0:
        return StopReason.POSE_UNSOLVABLE
    for i in range(3):
        aux[Aux.PSI_X_ESTIMATED + i] = work.psi[i]
    det = det_a_of_pose(work.pts, y, params.kin) / params.det_scale
    aux[Aux.DET_A_ESTIMATED] = det
    if abs(det) < params.det_limit:
        return StopReason.NEAR_SINGULARITY
    return StopReason.NONE


@njit(cache=True, _nrt=False)
def locked_supervisor(t, y, status, u, ref, aux, params, work):
    """The supervisor of mode 2 with psi_y locked, on the readings of :func:`locked_encoder_sensor`.

    Sensor status 2 (encoders that disagree about the rigid mechanism) is absurd, 3 unsolvable; then
    the common checks; then the transmission |dq/dpsi_z| relative to home below the ``det_limit`` is
    near a singularity. Writes (0, 0, psi_z) and the transmission to aux.
    """
    if status == 2:
        return StopReason.SENSOR_ABSURD
    if status == 3:
        return StopReason.POSE_UNSOLVABLE
    reason = _signal_checks(y, status, u, ref, params, work)
    if reason != StopReason.NONE:
        return reason
    est = work.estimate
    aux[Aux.PSI_X_ESTIMATED] = 0.0
    aux[Aux.PSI_Y_ESTIMATED] = 0.0
    aux[Aux.PSI_Z_ESTIMATED] = est[Estimate.LAST]
    aux[Aux.DET_A_ESTIMATED] = est[Estimate.TRANSMISSION] / params.det_scale
    if aux[Aux.DET_A_ESTIMATED] < params.det_limit:
        return StopReason.NEAR_SINGULARITY
    return StopReason.NONE


# --- loop kernels: the components bound, cached ---------------------------------------------------------


@njit(cache=True, _nrt=False, nogil=True)
def advance_mode_1(model, data, ticks):
    """The mode-1 loop on the analytic plant (see :func:`rehabkit.sim._loop_kernels.advance`)."""
    return advance(plant_step, encoder_sensor, backstepping_eso_controller, ankle_supervisor, model, data, ticks)


@njit(cache=True, _nrt=False, nogil=True)
def advance_mode_2_locked(model, data, ticks):
    """The loop of mode 2 as built (psi_y locked) on the analytic one-DOF plant."""
    return advance(locked_plant_step, locked_encoder_sensor, locked_backstepping_eso_controller, locked_supervisor,
                   model, data, ticks)  # fmt: skip
