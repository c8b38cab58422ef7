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
failure flag (1.0 when the sliders cannot be assembled).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rehabkit.mechanisms.ankle.kinematics import _newton_kernel, _rotation_factors

__all__ = ["AUX_SIZE", "platform_load", "plant_step", "actuator_zoh_step"]

AUX_SIZE = 11  # 0-6 written by the plant, 7-10 by the supervisor (estimated angles, det A)


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def platform_load(pts, psi, q, guide_x, c, rods, mode, mp_coeffs, passive, g5_local, m5, gravity, xi, rot_work):
    """Carriage loads ``xi`` (2,) for platform points ``pts`` (2, 3) and angles ``psi``; returns det A / scale.

    ``mode`` is 1 or 2 (the second RR axis), ``mp_coeffs`` the M_P polynomial
    (degrees, highest power first), ``passive`` 1.0 to apply it.
    """
    # rod directions
    u = np.empty((2, 3))
    for i in range(2):
        u[i, 0] = (pts[i, 0] - guide_x[i]) / rods[i]
        u[i, 1] = (pts[i, 1] + c) / rods[i]
        u[i, 2] = (pts[i, 2] - q[i]) / rods[i]
    if mode == 1:
        s0, s1, s2 = pts[1, 0] - pts[0, 0], pts[1, 1] - pts[0, 1], pts[1, 2] - pts[0, 2]
    else:
        s0, s1, s2 = pts[1, 0] + pts[0, 0], pts[1, 1] + pts[0, 1], pts[1, 2] + pts[0, 2]
    ns = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    s0, s1, s2 = s0 / ns, s1 / ns, s2 / ns
    n0, n1, n2 = _cross(0.0, 1.0, 0.0, s0, s1, s2)
    nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / nn, n1 / nn, n2 / nn
    mat = np.empty((3, 3))
    for i in range(2):
        m0, m1, m2 = _cross(pts[i, 0], pts[i, 1], pts[i, 2], u[i, 0], u[i, 1], u[i, 2])
        mat[0, i], mat[1, i], mat[2, i] = m0, m1, m2
    mat[0, 2], mat[1, 2], mat[2, 2] = n0, n1, n2
    # load moment about O: passive torque along X and the platform's weight at G5 = R g5
    _rotation_factors(psi, rot_work)
    rot = rot_work[1] @ rot_work[2] @ rot_work[0]
    gx = rot[0, 0] * g5_local[0] + rot[0, 1] * g5_local[1] + rot[0, 2] * g5_local[2]
    gy = rot[1, 0] * g5_local[0] + rot[1, 1] * g5_local[1] + rot[1, 2] * g5_local[2]
    gz = rot[2, 0] * g5_local[0] + rot[2, 1] * g5_local[1] + rot[2, 2] * g5_local[2]
    w0, w1, w2 = _cross(gx, gy, gz, m5 * gravity[0], m5 * gravity[1], m5 * gravity[2])
    deg = psi[0] * 180.0 / math.pi
    mp = 0.0
    for coef in mp_coeffs:
        mp = mp * deg + coef
    rhs = np.empty(3)
    rhs[0] = -(passive * mp + w0)
    rhs[1] = -w1
    rhs[2] = -w2
    sol = np.linalg.solve(mat, rhs)
    xi[0] = sol[0] * u[0, 2]
    xi[1] = sol[1] * u[1, 2]
    # det A = det of the moment block [B1 x u1; B2 x u2; s x c j] (rows)
    c0, c1, c2 = _cross(s0, s1, s2, 0.0, c, 0.0)
    det = (mat[0, 0] * (mat[1, 1] * c2 - mat[2, 1] * c1) - mat[1, 0] * (mat[0, 1] * c2 - mat[2, 1] * c0)
           + mat[2, 0] * (mat[0, 1] * c1 - mat[1, 1] * c0))  # fmt: skip
    return det


@njit(cache=True)
def actuator_zoh_step(q, v, decay, drive, dt):
    """Exact solution of ``q'' = -decay q' + drive`` over ``dt``; returns ``(q, v)``."""
    if decay * dt < 1e-9:
        return q + v * dt + 0.5 * drive * dt * dt, v + drive * dt
    e = math.exp(-decay * dt)
    frac = (1.0 - e) / decay
    return q + v * frac + drive * (dt - frac) / decay, v * e + drive * frac


@njit(cache=True)
def plant_step(t, dt, x, u, params, work, aux):
    """Advance the two actuators over ``dt`` with the voltages ``u`` held (see the module notes).

    ``params``: (home (2,3), guide_x (2,), c, rods (2,), k1, k2, mode, mp_coeffs (5,), passive,
    g5_local (3,), m5, gravity (3,), decay (2,), gain_u (2,), gain_xi (2,), stall_time (2,), det_scale).
    ``work``: (seed (3,), pts (2, 3), psi (3,), rot (6, 3, 3), xi (2,)).
    """
    home, guide_x, c, rods, k1, k2, mode, mp_coeffs, passive, g5, m5, gravity = params[:12]
    decay, gain_u, gain_xi, stall_time, det_scale = params[12:]
    seed, pts, psi, rot, xi = work
    q = x[:2]
    it, res = _newton_kernel(home, guide_x, c, rods, k1, k2, q, seed, 1e-12, 50, psi, pts)
    if it < 0:
        aux[6] = 1.0
        xi[0] = 0.0
        xi[1] = 0.0
    else:
        aux[6] = 0.0
        for i in range(3):
            seed[i] = psi[i]
            aux[i] = psi[i]
        det = platform_load(pts, psi, q, guide_x, c, rods, mode, mp_coeffs, passive, g5, m5, gravity, xi, rot)
        aux[5] = det / det_scale
    aux[3] = xi[0]
    aux[4] = xi[1]
    for j in range(2):
        if t >= stall_time[j]:  # a seized actuator: the carriage stays where it is
            x[2 + j] = 0.0
            continue
        drive = gain_u[j] * u[j] - gain_xi[j] * xi[j]
        x[j], x[2 + j] = actuator_zoh_step(x[j], x[2 + j], decay[j], drive, dt)
