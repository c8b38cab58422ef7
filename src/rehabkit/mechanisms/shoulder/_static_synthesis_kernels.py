"""Compiled residuals of the static synthesis (thesis formulation and corrected model), scalar code, no allocation.

The NumPy versions in :mod:`.static_synthesis` define the quantities, and ``tests/mechanisms/shoulder/test_kernels.py``
holds each kernel against its twin: :func:`thesis_residuals` is ``static_synthesis._thesis_vector`` (the residuals
of :func:`~rehabkit.mechanisms.shoulder.static_synthesis.thesis_static_objective`), :func:`corrected_model` is
``static_synthesis._corrected_model``, :func:`_cone_set` is ``static_synthesis._cones_from_parameters`` and
:func:`_arc` is :func:`~rehabkit.mechanisms.shoulder.geometry.link_arcs`. These exist because the solvers evaluate
them thousands of times (finite-difference Jacobians).
"""

from __future__ import annotations

import math

from numba import njit

from rehabkit.core._kernels import cross3, dot3, norm3
from rehabkit.mechanisms.shoulder._synthesis_kernels import _rotate


@njit(cache=True, inline="always")
def _arc(ax, ay, az, bx, by, bz):
    """The angle between two directions (rad), eqs. (4.4.59)-(4.4.61)."""
    c = dot3(ax, ay, az, bx, by, bz) / (norm3(ax, ay, az) * norm3(bx, by, bz))
    return math.acos(min(1.0, max(-1.0, c)))


@njit(cache=True, _nrt=False)
def thesis_residuals(x, problem, out):
    """The residual vector of the thesis's static objective (4.4.52)-(4.5.5) at the 30 unknowns ``x``.

    ``pts`` are e_11..e_15; ``loaded`` the 0-based rows j - 2 of the loaded positions; ``out`` receives
    ``(design j=2..5, |b_j|^2 - 1 j=1..5, |d_j|^2 - 1 j=1..5, tau_A - k.Q, tau_C - .., tau_E - .. per loaded j,
    [f7, f8, f9 terms j=1..5])``. Returns the sum of squares. NumPy twin: ``static_synthesis._thesis_vector``.
    ``problem`` = (a0, pts, loaded, weight, r_m, tau, model, right_angle).
    """
    a0, pts, loaded, weight, r_m, tau, model, right_angle = problem
    b1x, b1y, b1z, d1x, d1y, d1z = x[0], x[1], x[2], x[3], x[4], x[5]
    rn1, rn2, rn5, rn6 = x[26], x[27], x[28], x[29]
    n21 = rn1 * rn2
    r31 = n21 * rn5 * rn6
    r32 = n21
    na = norm3(a0[0], a0[1], a0[2])
    ax, ay, az = a0[0] / na, a0[1] / na, a0[2] / na
    nb = norm3(b1x, b1y, b1z)
    ux, uy, uz = b1x / nb, b1y / nb, b1z / nb
    e1x, e1y, e1z = pts[0, 0], pts[0, 1], pts[0, 2]
    ref = (e1x - d1x) ** 2 + (e1y - d1y) ** 2 + (e1z - d1z) ** 2
    nl = loaded.shape[0]
    i_b = 4
    i_d = 9
    i_t = 14
    i_x = 14 + 3 * nl
    out[i_b] = b1x * b1x + b1y * b1y + b1z * b1z - 1.0
    out[i_d] = d1x * d1x + d1y * d1y + d1z * d1z - 1.0
    if right_angle:
        out[i_x] = _arc(ax, ay, az, b1x, b1y, b1z) - 0.5 * math.pi
        out[i_x + 5] = _arc(b1x, b1y, b1z, d1x, d1y, d1z) - 0.5 * math.pi
        out[i_x + 10] = _arc(d1x, d1y, d1z, e1x, e1y, e1z) - 0.5 * math.pi
    li = 0
    for j in range(1, 5):
        ta, tc = x[14 + j - 1], x[18 + j - 1]
        phi = -ta
        eta = n21 * (ta - tc)
        cp, sp = math.cos(phi), math.sin(phi)
        ce, se = math.cos(eta), math.sin(eta)
        bx, by, bz = _rotate(ax, ay, az, cp, sp, b1x, b1y, b1z)
        if model == 0:
            wx, wy, wz = _rotate(ux, uy, uz, ce, se, d1x, d1y, d1z)
            dx, dy, dz = _rotate(ax, ay, az, cp, sp, wx, wy, wz)
        else:
            vx, vy, vz = _rotate(bx / nb, by / nb, bz / nb, ce, se, d1x - b1x, d1y - b1y, d1z - b1z)
            dx, dy, dz = vx + bx, vy + by, vz + bz
        ex, ey, ez = pts[j, 0], pts[j, 1], pts[j, 2]
        out[j - 1] = (ex - dx) ** 2 + (ey - dy) ** 2 + (ez - dz) ** 2 - ref
        out[i_b + j] = bx * bx + by * by + bz * bz - 1.0
        out[i_d + j] = dx * dx + dy * dy + dz * dz - 1.0
        if right_angle:
            out[i_x + j] = _arc(ax, ay, az, bx, by, bz) - 0.5 * math.pi
            out[i_x + 5 + j] = _arc(bx, by, bz, dx, dy, dz) - 0.5 * math.pi
            out[i_x + 10 + j] = _arc(dx, dy, dz, ex, ey, ez) - 0.5 * math.pi
        if li < nl and loaded[li] == j - 1:
            psi, alpha = x[6 + j - 1], x[10 + j - 1]
            cs, ss = math.cos(psi), math.sin(psi)
            # (4.3.60)-(4.3.66) at the precision point e_1j, A = a0 as given, B = U1 - A
            u1x, u1y, u1z = cross3(a0[0], a0[1], a0[2], ex - a0[0], ey - a0[1], ez - a0[2])
            u2x, u2y, u2z = cross3(bx, by, bz, ex - bx, ey - by, ez - bz)
            u3x, u3y, u3z = cross3(dx, dy, dz, ex - dx, ey - dy, ez - dz)
            u4x, u4y, u4z = -ey, ex, 0.0  # k x e
            u5x, u5y, u5z = cross3(-ss, cs, 0.0, ex, ey, ez)  # (R_z(psi) j) x e
            bbx, bby, bbz = u1x - a0[0], u1y - a0[1], u1z - a0[2]
            r1x, r1y, r1z = cross3(u5x, u5y, u5z, a0[0], a0[1], a0[2])  # U5 x A
            r2x, r2y, r2z = cross3(a0[0], a0[1], a0[2], u4x, u4y, u4z)  # A x U4
            det = dot3(u4x, u4y, u4z, r1x, r1y, r1z)
            k1 = dot3(r1x, r1y, r1z, bbx, bby, bbz) / det
            k2 = dot3(r1x, r1y, r1z, u2x, u2y, u2z) / det
            k3 = dot3(r1x, r1y, r1z, u3x, u3y, u3z) / det
            k4 = dot3(r2x, r2y, r2z, bbx, bby, bbz) / det
            k5 = dot3(r2x, r2y, r2z, u2x, u2y, u2z) / det
            k6 = dot3(r2x, r2y, r2z, u3x, u3y, u3z) / det
            k7 = -k1 + k2 * n21 + k3 * r31 - k3 * r31 * n21 / r32
            k8 = -k4 + k5 * n21 + k6 * r31 - k6 * r31 * n21 / r32
            k9 = -k2 * n21 + k3 * r31 * n21 / r32
            k10 = -k5 * n21 + k6 * r31 * n21 / r32
            k11 = -k3 * r31
            k12 = -k6 * r31
            # R_m = R_z(psi) R_y(alpha) r_m ; Q_F = W.(k x R_m), Q_G = W.((R_z j) x R_m)
            ca, sa = math.cos(alpha), math.sin(alpha)
            yx, yy, yz = ca * r_m[0] + sa * r_m[2], r_m[1], -sa * r_m[0] + ca * r_m[2]
            mx, my, mz = cs * yx - ss * yy, ss * yx + cs * yy, yz
            fx, fy, fz = -my, mx, 0.0
            gx, gy, gz = cross3(-ss, cs, 0.0, mx, my, mz)
            qf = dot3(weight[0], weight[1], weight[2], fx, fy, fz)
            qg = dot3(weight[0], weight[1], weight[2], gx, gy, gz)
            out[i_t + li] = tau + (k7 * qf + k8 * qg)
            out[i_t + nl + li] = tau + (k9 * qf + k10 * qg)
            out[i_t + 2 * nl + li] = tau + (k11 * qf + k12 * qg)
            li += 1
    m = i_x + (15 if right_angle else 0)
    f = 0.0
    for i in range(m):
        f += out[i] * out[i]
    return f


@njit(cache=True, inline="always")
def _cone_set(rho, u1, u2, min_cone):
    """Three cone angles filling ``rho`` (4.4.62), each at least ``min_cone``, from two free parameters."""
    e1, e2 = math.exp(u1), math.exp(u2)
    s = 1.0 + e1 + e2
    free = rho - 4.0 * min_cone
    return min_cone + free / s, min_cone + 0.5 * free * e1 / s, min_cone + free * e2 / s


@njit(cache=True, _nrt=False)
def corrected_model(x, problem, out):
    """The corrected static model at ``x = (b1, d1, phi_12..1n, eta_12..1n, u1..u4)``, model B.

    Fills ``eq`` (``|b1|^2 - 1, |d1|^2 - 1``, design j = 2..n), ``tau`` (loaded x 3: holding torques at gears A, C,
    E in N m by ``tau_gear = M^-T tau_q``), ``arcs`` (rho1, rho2, rho3) and ``gears``
    (R_n1, R_n2, R_n5, R_n6, then the six cone angles). NumPy twin: ``static_synthesis._corrected_model``.
    ``problem`` = (a0, pts, loaded, weight, lever, min_cone), ``out`` = (eq, tau, arcs, gears).
    """
    a0, pts, loaded, weight, lever, min_cone = problem
    eq, tau, arcs, gears = out
    n = pts.shape[0]
    b1x, b1y, b1z, d1x, d1y, d1z = x[0], x[1], x[2], x[3], x[4], x[5]
    na = norm3(a0[0], a0[1], a0[2])
    ax, ay, az = a0[0] / na, a0[1] / na, a0[2] / na
    nb = norm3(b1x, b1y, b1z)
    ux, uy, uz = b1x / nb, b1y / nb, b1z / nb
    e1x, e1y, e1z = pts[0, 0], pts[0, 1], pts[0, 2]
    ref = (e1x - d1x) ** 2 + (e1y - d1y) ** 2 + (e1z - d1z) ** 2
    eq[0] = b1x * b1x + b1y * b1y + b1z * b1z - 1.0
    eq[1] = d1x * d1x + d1y * d1y + d1z * d1z - 1.0
    rho1 = _arc(ax, ay, az, b1x, b1y, b1z)
    rho2 = _arc(b1x, b1y, b1z, d1x, d1y, d1z)
    arcs[0], arcs[1], arcs[2] = rho1, rho2, _arc(d1x, d1y, d1z, e1x, e1y, e1z)
    k = 6 + 2 * (n - 1)
    c1, c2, c3 = _cone_set(rho1, x[k], x[k + 1], min_cone)
    c4, c5, c6 = _cone_set(rho2, x[k + 2], x[k + 3], min_cone)
    rn1, rn2 = math.sin(c1) / math.sin(c2), math.sin(c2) / math.sin(c3)
    rn5, rn6 = math.sin(c4) / math.sin(c5), math.sin(c5) / math.sin(c6)
    gears[0], gears[1], gears[2], gears[3] = rn1, rn2, rn5, rn6
    gears[4], gears[5], gears[6], gears[7], gears[8], gears[9] = c1, c2, c3, c4, c5, c6
    n21 = rn1 * rn2
    r31 = n21 * rn5 * rn6
    li = 0
    nl = loaded.shape[0]
    wx_, wy_, wz_ = weight[0], weight[1], weight[2]
    for j in range(1, n):
        phi, eta = x[6 + j - 1], x[6 + n - 1 + j - 1]
        cp, sp = math.cos(phi), math.sin(phi)
        ce, se = math.cos(eta), math.sin(eta)
        wx, wy, wz = _rotate(ux, uy, uz, ce, se, d1x, d1y, d1z)
        dx, dy, dz = _rotate(ax, ay, az, cp, sp, wx, wy, wz)
        ex, ey, ez = pts[j, 0], pts[j, 1], pts[j, 2]
        eq[1 + j] = (ex - dx) ** 2 + (ey - dy) ** 2 + (ez - dz) ** 2 - ref
        if li < nl and loaded[li] == j - 1:
            bx, by, bz = _rotate(ax, ay, az, cp, sp, ux, uy, uz)
            nd = norm3(dx, dy, dz)
            ne = norm3(ex, ey, ez)
            ex, ey, ez = ex / ne, ey / ne, ez / ne
            # joint torques tau_q = -W . (L q_axis x e)
            px, py, pz = cross3(ax, ay, az, ex, ey, ez)
            t_phi = -lever * dot3(wx_, wy_, wz_, px, py, pz)
            px, py, pz = cross3(bx, by, bz, ex, ey, ez)
            t_eta = -lever * dot3(wx_, wy_, wz_, px, py, pz)
            px, py, pz = cross3(dx / nd, dy / nd, dz / nd, ex, ey, ez)
            t_mu = -lever * dot3(wx_, wy_, wz_, px, py, pz)
            tau[li, 0] = -t_phi + n21 * t_eta
            tau[li, 1] = -n21 * t_eta + r31 * t_mu
            tau[li, 2] = -r31 * t_mu
            li += 1
