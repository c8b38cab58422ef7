"""Compiled kernels of the ankle's kinematics: real-time Newton forward kinematics and slider motion.

The readable forms are in :mod:`rehabkit.mechanisms.ankle.kinematics` (NumPy, eqs. (4.48)-(4.64));
``tests/mechanisms/ankle/test_kinematics.py`` holds each kernel against them. Every kernel takes the
geometry as a :class:`~rehabkit.mechanisms.ankle.geometry.KinematicParams` (``kin``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["newton_kernel", "rotate_mode", "slider_motion_kernel", "locked_slider_motion"]


@njit(cache=True, inline="always")
def _ry(c, s, w0, w1, w2):
    return c * w0 + s * w2, w1, -s * w0 + c * w2


@njit(cache=True, inline="always")
def _ry1(c, s, w0, w1, w2):  # dR_y/dangle w
    return -s * w0 + c * w2, 0.0, -c * w0 - s * w2


@njit(cache=True, inline="always")
def _ry2(c, s, w0, w1, w2):  # d2R_y/dangle2 w
    return -c * w0 - s * w2, 0.0, s * w0 - c * w2


@njit(cache=True, inline="always")
def rotate_mode(k1, ca, sa, cb, sb, v0, v1, v2):
    """``R v``, ``dR/da v`` and ``dR/db v`` for the two-angle rotation of a mode (9 numbers).

    Mode 1 (``k1 = 0``): ``R = R_y(b) R_x(a)`` with a = psi_x, b = psi_y.
    Mode 2 (``k1 = 1``): ``R = R_y(a) R_z(b)`` with a = psi_y, b = psi_z.
    These are (4.51) with the mode's locked angle at zero, in closed form.
    """
    if k1 == 0:
        w0, w1, w2 = v0, ca * v1 - sa * v2, sa * v1 + ca * v2  # R_x v
        d0, d1, d2 = 0.0, -sa * v1 - ca * v2, ca * v1 - sa * v2  # R_x' v
        x, y, z = cb * w0 + sb * w2, w1, -sb * w0 + cb * w2
        xa, ya, za = cb * d0 + sb * d2, d1, -sb * d0 + cb * d2
        xb, yb, zb = -sb * w0 + cb * w2, 0.0, -cb * w0 - sb * w2
    else:
        w0, w1, w2 = cb * v0 - sb * v1, sb * v0 + cb * v1, v2  # R_z v
        d0, d1, d2 = -sb * v0 - cb * v1, cb * v0 - sb * v1, 0.0  # R_z' v
        x, y, z = ca * w0 + sa * w2, w1, -sa * w0 + ca * w2
        xa, ya, za = -sa * w0 + ca * w2, 0.0, -ca * w0 - sa * w2
        xb, yb, zb = ca * d0 + sa * d2, d1, -sa * d0 + ca * d2
    return x, y, z, xa, ya, za, xb, yb, zb


@njit(cache=True, inline="always")
def newton_kernel(kin, q, seed, tolerance, max_iterations, out, pts):
    """Compiled Newton iteration of :func:`solve_forward_kinematics` (same equations as the NumPy IK).

    The residual is ``IK(psi) - q`` with the minus branch (4.48)-(4.49) and the
    Jacobian the derivative route (4.54) for unit rates of the mode's two
    angles, both from :func:`rotate_mode`. Steps are least squares with a
    singular-value cut-off and never rotate more than 0.2 rad. Returns
    ``(iterations, residual)``, iterations -1 on failure.
    """
    home, guide_x, c, rods, k1, k2 = kin.home_points, kin.guide_x, kin.c, kin.rod_lengths, kin.k1, kin.k2
    a = seed[k1]
    b = seed[k2]
    residual = np.inf
    for iteration in range(max_iterations + 1):
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        residual = 0.0
        res0 = res1 = 0.0
        j00 = j01 = j10 = j11 = 0.0
        for i in range(2):
            x, y, z, xa, ya, za, xb, yb, zb = rotate_mode(k1, ca, sa, cb, sb, home[i, 0], home[i, 1], home[i, 2])
            pts[i, 0], pts[i, 1], pts[i, 2] = x, y, z
            dx, dy = x - guide_x[i], y + c
            rad = rods[i] ** 2 - dx * dx - dy * dy
            if not rad > 0.0:
                return -1, np.inf
            sq = np.sqrt(rad)
            r = z - sq - q[i]
            ja = za + (dx * xa + dy * ya) / sq
            jb = zb + (dx * xb + dy * yb) / sq
            if i == 0:
                res0, j00, j01 = r, ja, jb
            else:
                res1, j10, j11 = r, ja, jb
            residual = max(residual, abs(r))
        if residual <= tolerance:
            out[0] = out[1] = out[2] = 0.0
            out[k1] = a
            out[k2] = b
            return iteration, residual
        if iteration == max_iterations:
            break
        # least squares through the eigen-decomposition of J^T J, dropping a
        # direction whose singular value is below 1e-10 of the largest (the
        # mode-2 home singularity): the step stays along what the actuators control
        a11 = j00 * j00 + j10 * j10
        a22 = j01 * j01 + j11 * j11
        a12 = j00 * j01 + j10 * j11
        b1 = j00 * res0 + j10 * res1
        b2 = j01 * res0 + j11 * res1
        mean = 0.5 * (a11 + a22)
        spread = np.sqrt(0.25 * (a11 - a22) ** 2 + a12 * a12)
        big, small = mean + spread, mean - spread
        if not big > 0.0:
            return -1, residual
        if small > 1e-20 * big:
            det = a11 * a22 - a12 * a12
            s1 = (a22 * b1 - a12 * b2) / det
            s2 = (a11 * b2 - a12 * b1) / det
        else:
            if abs(a12) > 0.0:
                e1, e2 = big - a22, a12
            elif a11 >= a22:
                e1, e2 = 1.0, 0.0
            else:
                e1, e2 = 0.0, 1.0
            norm = np.sqrt(e1 * e1 + e2 * e2)
            e1, e2 = e1 / norm, e2 / norm
            t = (e1 * b1 + e2 * b2) / big
            s1, s2 = t * e1, t * e2
        largest = max(abs(s1), abs(s2))
        if not largest < np.inf:
            return -1, np.inf
        if largest > 0.2:
            s1 *= 0.2 / largest
            s2 *= 0.2 / largest
        a -= s1
        b -= s2
    return -1, residual


@njit(cache=True, inline="always")
def _put_row(out, r, v):
    out[r, 0], out[r, 1], out[r, 2] = v[0], v[1], v[2]


@njit(cache=True, inline="always")
def _rotate_mode2(k1, ca, sa, cb, sb, v0, v1, v2, out):
    """``out[0..5] = (R v, dR/da v, dR/db v, d2R/da2 v, d2R/dadb v, d2R/db2 v)`` for the mode's rotation.

    The angles (a, b) are as in :func:`rotate_mode`; ``out`` is (6, 3).
    """
    if k1 == 0:  # R_y(b) R_x(a): differentiate R_x by a, R_y by b
        w0, w1, w2 = v0, ca * v1 - sa * v2, sa * v1 + ca * v2
        a0, a1, a2 = 0.0, -sa * v1 - ca * v2, ca * v1 - sa * v2
        aa0, aa1, aa2 = 0.0, -ca * v1 + sa * v2, -sa * v1 - ca * v2
        _put_row(out, 0, _ry(cb, sb, w0, w1, w2))
        _put_row(out, 1, _ry(cb, sb, a0, a1, a2))
        _put_row(out, 2, _ry1(cb, sb, w0, w1, w2))
        _put_row(out, 3, _ry(cb, sb, aa0, aa1, aa2))
        _put_row(out, 4, _ry1(cb, sb, a0, a1, a2))
        _put_row(out, 5, _ry2(cb, sb, w0, w1, w2))
    else:  # R_y(a) R_z(b): differentiate R_y by a, R_z by b
        w0, w1, w2 = cb * v0 - sb * v1, sb * v0 + cb * v1, v2
        b0, b1, b2 = -sb * v0 - cb * v1, cb * v0 - sb * v1, 0.0
        bb0, bb1, bb2 = -cb * v0 + sb * v1, -sb * v0 - cb * v1, 0.0
        _put_row(out, 0, _ry(ca, sa, w0, w1, w2))
        _put_row(out, 1, _ry1(ca, sa, w0, w1, w2))
        _put_row(out, 2, _ry(ca, sa, b0, b1, b2))
        _put_row(out, 3, _ry2(ca, sa, w0, w1, w2))
        _put_row(out, 4, _ry1(ca, sa, b0, b1, b2))
        _put_row(out, 5, _ry(ca, sa, bb0, bb1, bb2))


@njit(cache=True, inline="always")
def _slider_from_point(position, velocity, acceleration, guide_x, c, rod):
    """Slider position, rate and acceleration (minus branch, 4.48) of a platform point moving as given.

    ``q = z - sqrt(L^2 - (x - x_A)^2 - (y + c)^2)`` differentiated twice; ``ok`` is False when the
    point is out of the rod's reach. The point's motion is three (x, y, z) tuples.
    """
    x, y, z = position
    xd, yd, zd = velocity
    xdd, ydd, zdd = acceleration
    dx, dy = x - guide_x, y + c
    rad = rod * rod - dx * dx - dy * dy
    if not rad > 0.0:
        return False, np.nan, np.nan, np.nan
    root = np.sqrt(rad)
    first = dx * xd + dy * yd
    return (True, z - root, zd + first / root,
            zdd + (dx * xdd + xd * xd + dy * ydd + yd * yd) / root + first * first / root**3)  # fmt: skip


@njit(cache=True)
def slider_motion_kernel(kin, angles, rates, accels, out):
    """Compiled inverse kinematics with derivatives: ``out[n] = (q1, q2, q1', q2', q1'', q2'')``.

    The derivative route (4.54)-(4.64) for the mode's two angles (a, b):
    ``B' = B_a a' + B_b b'``, ``B'' = B_a a'' + B_b b'' + B_aa a'^2 + 2 B_ab a' b' + B_bb b'^2``.
    Returns the index of the first unreachable sample, or -1.
    """
    home, guide_x, c, rods, k1, k2 = kin.home_points, kin.guide_x, kin.c, kin.rod_lengths, kin.k1, kin.k2
    d = np.empty((6, 3))
    for n in range(angles.shape[0]):
        a, b = angles[n, k1], angles[n, k2]
        ad, bd = rates[n, k1], rates[n, k2]
        add, bdd = accels[n, k1], accels[n, k2]
        ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
        for leg in range(2):
            _rotate_mode2(k1, ca, sa, cb, sb, home[leg, 0], home[leg, 1], home[leg, 2], d)
            x, y, z = d[0, 0], d[0, 1], d[0, 2]
            xd = d[1, 0] * ad + d[2, 0] * bd
            yd = d[1, 1] * ad + d[2, 1] * bd
            zd = d[1, 2] * ad + d[2, 2] * bd
            xdd = d[1, 0] * add + d[2, 0] * bdd + d[3, 0] * ad * ad + 2 * d[4, 0] * ad * bd + d[5, 0] * bd * bd
            ydd = d[1, 1] * add + d[2, 1] * bdd + d[3, 1] * ad * ad + 2 * d[4, 1] * ad * bd + d[5, 1] * bd * bd
            zdd = d[1, 2] * add + d[2, 2] * bdd + d[3, 2] * ad * ad + 2 * d[4, 2] * ad * bd + d[5, 2] * bd * bd
            ok, q, qd, qdd = _slider_from_point((x, y, z), (xd, yd, zd), (xdd, ydd, zdd), guide_x[leg], c, rods[leg])
            if not ok:
                return n
            out[n, leg] = q
            out[n, 2 + leg] = qd
            out[n, 4 + leg] = qdd
    return -1


@njit(cache=True, inline="always")
def locked_slider_motion(kin, theta, d, out):
    """Mode 2 with psi_y locked at 0 (the built robot): the sliders as functions of psi_z = ``theta``.

    ``out`` (6,) = (q1, q2, dq1/dtheta, dq2/dtheta, d2q1/dtheta2, d2q2/dtheta2): the derivative route of
    :func:`slider_motion_kernel` for a unit rate of psi_z; ``d`` is (6, 3) scratch. Returns False when
    a leg cannot reach.
    """
    home, guide_x, c, rods = kin.home_points, kin.guide_x, kin.c, kin.rod_lengths
    ct, st = np.cos(theta), np.sin(theta)
    for leg in range(2):
        _rotate_mode2(1, 1.0, 0.0, ct, st, home[leg, 0], home[leg, 1], home[leg, 2], d)
        point = (d[0, 0], d[0, 1], d[0, 2])
        rate, curvature = (d[2, 0], d[2, 1], d[2, 2]), (d[5, 0], d[5, 1], d[5, 2])
        ok, q, qd, qdd = _slider_from_point(point, rate, curvature, guide_x[leg], c, rods[leg])
        if not ok:
            return False
        out[leg] = q
        out[2 + leg] = qd
        out[4 + leg] = qdd
    return True
