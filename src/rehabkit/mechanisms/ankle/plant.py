"""The ankle robot as a plant for closed-loop simulation (compiled).

State ``x = (q1, q2, q1', q2')``. Each actuator follows the screw-driven DC
model (6.8), ``q'' = -(alpha/J_eq) q' - (p/J_eq) xi + (beta/J_eq) u``; with the
voltage and the load xi held over a control period the model is linear and is
integrated exactly. The load xi_i on each carriage comes from the mechanism:
at the start of every period the platform pose is found from the true slider
positions (compiled Newton forward kinematics, seeded by the previous pose),
and the platform's moment balance about O,

    [B1 x u1 | B2 x u2 | n] (f1, f2, tau_c) = -(M_P(psi_x) x_hat + G5 x W5),

gives the rod forces f_i and xi_i = f_i u_iz. This is the stacked
Newton-Euler statics of :mod:`rehabkit.mechanisms.ankle.statics` with
massless rods (5 g each, 1.5 % of the platform) and without the platform's
inertial moment (at most 0.07 N m on the co-simulation profile against
M_P up to 59 N m); a test holds the two together. F_P passes through O and
loads no actuator.

``aux`` layout written by :func:`plant_step`: 0-2 true platform angles, 3-4
loads xi (N), 5 det A / (e13 e23 c) of the true pose, 6 forward-kinematics
failure flag (1.0 when the sliders cannot be assembled); 11 the loop-closure
error of a multibody plant (m; 0 here, where the loops close exactly).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rehabkit.mechanisms.ankle.kinematics import _newton_kernel, locked_slider_motion

__all__ = [
    "AUX_SIZE",
    "platform_load",
    "det_a_of_pose",
    "plant_step",
    "actuator_zoh_step",
    "zoh_coefficients",
    "track_pose",
    "pose_history",
    "cog_coordinates",
    "locked_plant_start",
    "locked_plant_step",
]

AUX_SIZE = 12  # 0-6 written by the plant, 7-10 by the supervisor (estimated angles, det A), 11 loop-closure error (m)


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def _moment_columns(pts, q, guide_x, c, rods, mode):
    """``B1 x u1``, ``B2 x u2`` (the moment rows of A), the unit second RR axis s, and u1z, u2z."""
    u00 = (pts[0, 0] - guide_x[0]) / rods[0]
    u01 = (pts[0, 1] + c) / rods[0]
    u02 = (pts[0, 2] - q[0]) / rods[0]
    u10 = (pts[1, 0] - guide_x[1]) / rods[1]
    u11 = (pts[1, 1] + c) / rods[1]
    u12 = (pts[1, 2] - q[1]) / rods[1]
    if mode == 1:
        s0, s1, s2 = pts[1, 0] - pts[0, 0], pts[1, 1] - pts[0, 1], pts[1, 2] - pts[0, 2]
    else:
        s0, s1, s2 = pts[1, 0] + pts[0, 0], pts[1, 1] + pts[0, 1], pts[1, 2] + pts[0, 2]
    ns = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    a0, a1, a2 = _cross(pts[0, 0], pts[0, 1], pts[0, 2], u00, u01, u02)
    b0, b1, b2 = _cross(pts[1, 0], pts[1, 1], pts[1, 2], u10, u11, u12)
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
def platform_load(pts, psi, q, guide_x, c, rods, mode, mp_coeffs, passive, g5_local, m5, gravity, xi):
    """Carriage loads ``xi`` (2,) for platform points ``pts`` (2, 3) and angles ``psi``; returns det A.

    ``mode`` is 1 or 2 (the second RR axis), ``mp_coeffs`` the M_P polynomial
    (degrees, highest power first), ``passive`` 1.0 to apply it, ``g5_local``
    the platform's centre of gravity in the basis (b1, b2, b1 x b2) of the home
    points (:func:`cog_coordinates`). No allocation; the 3x3 balance is solved by
    Cramer's rule. ``det A`` is the determinant of the moment block
    ``[B1 x u1; B2 x u2; s x c j]`` of (4.44), in m^3.
    """
    a0, a1, a2, b0, b1, b2, s0, s1, s2, u02, u12 = _moment_columns(pts, q, guide_x, c, rods, mode)
    n0, n1, n2 = _cross(0.0, 1.0, 0.0, s0, s1, s2)
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    # load moment about O: passive torque along X and the platform's weight at G5 = R g5, where
    # g5 = g5_local[0] b1 + g5_local[1] b2 + g5_local[2] (b1 x b2) in the home points' basis, so
    # that R g5 follows from the rotated points without trigonometry
    cx, cy, cz = _cross(pts[0, 0], pts[0, 1], pts[0, 2], pts[1, 0], pts[1, 1], pts[1, 2])
    gx = g5_local[0] * pts[0, 0] + g5_local[1] * pts[1, 0] + g5_local[2] * cx
    gy = g5_local[0] * pts[0, 1] + g5_local[1] * pts[1, 1] + g5_local[2] * cy
    gz = g5_local[0] * pts[0, 2] + g5_local[1] * pts[1, 2] + g5_local[2] * cz
    w0, w1, w2 = _cross(gx, gy, gz, m5 * gravity[0], m5 * gravity[1], m5 * gravity[2])
    r0, r1, r2 = -(passive * passive_torque_value(mp_coeffs, psi[0]) + w0), -w1, -w2
    # Cramer's rule on [a | b | n] (f1, f2, tau) = r
    det3 = a0 * (b1 * n2 - b2 * n1) - b0 * (a1 * n2 - a2 * n1) + n0 * (a1 * b2 - a2 * b1)
    f1 = (r0 * (b1 * n2 - b2 * n1) - b0 * (r1 * n2 - r2 * n1) + n0 * (r1 * b2 - r2 * b1)) / det3
    f2 = (a0 * (r1 * n2 - r2 * n1) - r0 * (a1 * n2 - a2 * n1) + n0 * (a1 * r2 - a2 * r1)) / det3
    xi[0] = f1 * u02
    xi[1] = f2 * u12
    c0, c1, c2 = _cross(s0, s1, s2, 0.0, c, 0.0)
    return a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)


def cog_coordinates(home_points: np.ndarray, cog: np.ndarray) -> np.ndarray:
    """Coordinates of ``cog`` in the basis (b1, b2, b1 x b2) of the home points, for :func:`platform_load`."""
    b1, b2 = home_points
    basis = np.column_stack([b1, b2, np.cross(b1, b2)])
    return np.linalg.solve(basis, cog)


def pose_history(start) -> np.ndarray:
    """History array for :func:`track_pose` starting at the pose ``start`` (3,)."""
    h = np.full((3, 3), np.nan)
    h[1] = start
    return h


@njit(cache=True, inline="always")
def track_pose(home, guide_x, c, rods, k1, k2, q, history, psi, pts):
    """Forward kinematics along a trajectory: Newton from the linear extrapolation of the last two poses.

    ``history`` (3, 3) holds the previous and the last pose (NaN in row 0 before the
    second call), updated, and scratch in row 2 (:func:`pose_history`). Returns
    Newton's iteration count, -1 on failure.
    """
    guess = history[2]
    for i in range(3):
        last = history[1, i]
        guess[i] = last if math.isnan(history[0, i]) else 2.0 * last - history[0, i]
    it, res = _newton_kernel(home, guide_x, c, rods, k1, k2, q, guess, 1e-12, 50, psi, pts)
    if it < 0 and not math.isnan(history[0, 0]):  # the extrapolation overshot: start from the last pose
        it, res = _newton_kernel(home, guide_x, c, rods, k1, k2, q, history[1], 1e-12, 50, psi, pts)
    if it >= 0:
        for i in range(3):
            history[0, i] = history[1, i]
            history[1, i] = psi[i]
    return it


@njit(cache=True, inline="always")
def det_a_of_pose(pts, q, guide_x, c, rods, mode):
    """det A (m^3) of (4.44) at platform points ``pts`` and sliders ``q``: the determinant of its moment block."""
    a0, a1, a2, b0, b1, b2, s0, s1, s2, _, _ = _moment_columns(pts, q, guide_x, c, rods, mode)
    c0, c1, c2 = _cross(s0, s1, s2, 0.0, c, 0.0)
    return a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)


def zoh_coefficients(rate: float, dt: float) -> np.ndarray:
    """``(e, f, g)`` such that ``q'' = -rate q' + drive`` held over ``dt`` gives
    ``q+ = q + f v + g drive`` and ``v+ = e v + f drive`` exactly."""
    if rate * dt < 1e-9:
        return np.array([1.0, dt, 0.5 * dt * dt])
    e = math.exp(-rate * dt)
    f = (1.0 - e) / rate
    return np.array([e, f, (dt - f) / rate])


@njit(cache=True, inline="always")
def actuator_zoh_step(q, v, coeffs, drive):
    """One exact zero-order-hold step of ``q'' = -rate q' + drive`` with :func:`zoh_coefficients`."""
    e, f, g = coeffs[0], coeffs[1], coeffs[2]
    return q + f * v + g * drive, e * v + f * drive


@njit(cache=True, inline="always")
def plant_output(x, params, work, aux):
    """Platform pose and carriage loads of the state ``x``: fills ``aux[0:7]`` and the held load in ``work``."""
    home, guide_x, c, rods, k1, k2, mode, mp_coeffs, passive, g5, m5, gravity = params[:12]
    det_scale = params[16]
    history, pts, psi, xi = work
    q = x[:2]
    if track_pose(home, guide_x, c, rods, k1, k2, q, history, psi, pts) < 0:
        aux[6] = 1.0
        xi[0] = 0.0
        xi[1] = 0.0
    else:
        aux[6] = 0.0
        for i in range(3):
            aux[i] = psi[i]
        det = platform_load(pts, psi, q, guide_x, c, rods, mode, mp_coeffs, passive, g5, m5, gravity, xi)
        aux[5] = det / det_scale
    aux[3] = xi[0]
    aux[4] = xi[1]


@njit(cache=True, _nrt=False)
def plant_step(t, dt, x, u, params, work, aux):
    """Advance the two actuators over ``dt`` with the voltages ``u`` and the loads held, then update the outputs.

    ``params``: (home (2,3), guide_x (2,), c, rods (2,), k1, k2, mode, mp_coeffs (5,), passive,
    g5 (3,) (:func:`cog_coordinates`), m5, gravity (3,), zoh (2, 3) (:func:`zoh_coefficients` per actuator for
    its alpha/J_eq and the period), gain_u (2,), gain_xi (2,), stall_time (2,), det_scale).
    ``work``: (history (3, 3) of :func:`pose_history`, pts (2, 3), psi (3,), xi (2,)), with ``xi`` the
    loads of the current state (call :func:`plant_output` once before the first step).
    """
    zoh, gain_u, gain_xi, stall_time = params[12:16]
    xi = work[3]
    for j in range(2):
        if t >= stall_time[j]:  # a seized actuator: the carriage stays where it is
            x[2 + j] = 0.0
            continue
        drive = gain_u[j] * u[j] - gain_xi[j] * xi[j]
        x[j], x[2 + j] = actuator_zoh_step(x[j], x[2 + j], zoh[j], drive)
    plant_output(x, params, work, aux)


# --- mode 2 as built: psi_y locked, one degree of freedom driven by two actuators -----------------
#
# With the locking piece (thesis §5.4) the platform turns about Z only (R = R_z(theta), theta = psi_z)
# and the sliders follow q_i = f_i(theta) (:func:`locked_slider_motion`). Each actuator obeys (6.8),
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
    """Sliders, platform angle and transmission of the locked state; ``x`` and ``aux[0:3], aux[5:7]``."""
    home, guide_x, c, rods = params[0], params[1], params[2], params[3]
    trans_scale = params[11]
    state, d, qs, xi = work
    if not locked_slider_motion(home, guide_x, c, rods, state[0], d, qs):
        aux[6] = 1.0
        return
    aux[6] = 0.0
    x[0] = qs[0]
    x[1] = qs[1]
    x[2] = qs[2] * state[1]
    x[3] = qs[3] * state[1]
    aux[0] = 0.0
    aux[1] = 0.0
    aux[2] = state[0]
    aux[3] = xi[0]
    aux[4] = xi[1]
    aux[5] = math.sqrt(qs[2] * qs[2] + qs[3] * qs[3]) / trans_scale


@njit(cache=True, _nrt=False)
def locked_plant_start(x, params, work, aux):
    """Before the first step: the outputs, and the least-squares static split of the load (a plant at rest)."""
    cog, m5, gravity = params[4], params[5], params[6]
    state, _, qs, xi = work
    locked_plant_output(x, params, work, aux)
    mz = _locked_load_moment(state[0], cog, m5, gravity)
    ss = qs[2] * qs[2] + qs[3] * qs[3]
    for j in range(2):
        xi[j] = -mz * qs[2 + j] / ss
    aux[3] = xi[0]
    aux[4] = xi[1]


@njit(cache=True, _nrt=False)
def locked_plant_step(t, dt, x, u, params, work, aux):
    """One period of the locked mode-2 plant (see the block comment above) with the voltages ``u`` held.

    ``params``: (home, guide_x, c, rods, cog (3,) in the home platform frame, m5, gravity (3,),
    gain_u (2,), gain_xi (2,), rate (2,) = alpha/J_eq, stall_time (2,), trans_scale).
    ``work``: ((theta, theta'), d (6, 3), sliders (6,) of :func:`locked_slider_motion`, xi (2,)).
    ``aux[3:5]`` are the loads over the period just simulated (at its start); ``aux[5]`` is the
    transmission |dq/dpsi_z| relative to home. A seized actuator stops the whole platform.
    """
    cog, m5, gravity, gain_u, gain_xi, rate, stall_time = params[4:11]
    state, _, qs, xi = work
    th, om = state[0], state[1]
    if t >= stall_time[0] or t >= stall_time[1]:
        state[1] = 0.0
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
        drive = (force + _locked_load_moment(th, cog, m5, gravity) - curv * om * om) / meff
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
        state[0] = th + f * om + g * drive
        state[1] = e * om + f * drive
    locked_plant_output(x, params, work, aux)
