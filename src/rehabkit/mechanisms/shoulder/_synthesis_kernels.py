"""Compiled residuals, analytic Jacobians and a Levenberg-Marquardt solver for the kinematic synthesis.

The unknowns of the displacement-matrix synthesis (shoulder thesis §3.3.2) for n precision points are

    x = (b1x, b1y, b1z, d1x, d1y, d1z, phi_12 .. phi_1n, eta_12 .. eta_1n)        (2n + 4 values)

and the residual vector, whose sum of squares is the thesis's objective FO (3.3.15)-(3.3.18), is

    r = (|e_1j - d_1j|^2 - |e_1 - d_1|^2  for j = 2..n,      (design equation (3.3.1))
         |b_1j|^2 - 1                     for j = 1..n,      (unit sphere (3.3.12))
         |d_1j|^2 - 1                     for j = 1..n)      (unit sphere (3.3.13))

with ``b_1j = R_{phi,a0} b1`` (3.3.2), (3.3.10), and ``d_1j`` by model B, ``R_{phi,a0} R_{eta,b1} d1`` (the rigid
motion of link 2, as (2.2.3)), or model A, the literal (3.3.11), ``R_{eta,b_1j}(d1 - b1) + b_1j``. Rotation axes
are normalised inside the rotations (Mathematica's ``RotationMatrix`` does the same).

Everything here is plain scalar arithmetic on preallocated arrays: the per-iteration kernels are compiled with
``_nrt=False`` and never allocate; only :func:`solve_batch` allocates its workspace, once per batch.

Each kernel has a readable NumPy twin, and ``tests/mechanisms/shoulder/test_kernels.py`` holds them together:
the residuals are :func:`rehabkit.mechanisms.shoulder.synthesis.kinematic_objective` (its ``residuals``), the
analytic Jacobian is checked against finite differences of that twin, :func:`_rotate` is the Phi matrix (3.2.13)
``axis_angle_matrix(t, u) @ v``, and one Levenberg-Marquardt step is ``x + solve(J^T J + mu I, -J^T r)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rehabkit.core._kernels import cross3, dot3, norm3

#: Status codes of :func:`lm_solve`.
STATUS_TARGET = 0  # the sum of squares fell below the target
STATUS_STALLED = 1  # the step became negligible (a minimum or the rounding floor)
STATUS_MAX_ITER = 2  # the iteration limit was reached
STATUS_BAD = 3  # a non-finite value or a zero axis


@njit(cache=True, inline="always")
def _rotate(ux, uy, uz, c, s, vx, vy, vz):
    """Rodrigues: R(u, t) v = c v + s (u x v) + (1 - c)(u.v) u for a unit u, c = cos t, s = sin t.

    NumPy twin: ``rehabkit.core.rotations.axis_angle_matrix(t, u) @ v``, the Phi matrix (3.2.13).
    """
    wx, wy, wz = cross3(ux, uy, uz, vx, vy, vz)
    k = (1.0 - c) * dot3(ux, uy, uz, vx, vy, vz)
    return c * vx + s * wx + k * ux, c * vy + s * wy + k * uy, c * vz + s * wz + k * uz


@njit(cache=True, inline="always")
def _daxis(u, c, s, w, g):
    """g^T d(R(u, t) w)/du for a unit u, as a vector: s (w x g) + (1 - c)((u.w) g + (g.u) w).

    NumPy twin: ``g @ J`` with ``J`` the derivative of ``axis_angle_matrix(t, u, normalize=False) @ w`` in ``u``.
    ``u``, ``w``, ``g`` are (x, y, z) tuples.
    """
    ux, uy, uz = u
    wx, wy, wz = w
    gx, gy, gz = g
    qx, qy, qz = cross3(wx, wy, wz, gx, gy, gz)
    uw = dot3(ux, uy, uz, wx, wy, wz)
    gu = dot3(gx, gy, gz, ux, uy, uz)
    v = 1.0 - c
    return s * qx + v * (uw * gx + gu * wx), s * qy + v * (uw * gy + gu * wy), s * qz + v * (uw * gz + gu * wz)


@njit(cache=True, _nrt=False)
def residual_jacobian(x, a0, pts, model, r, jac, want_jac):
    """Fill ``r`` (3n-1) and, if ``want_jac``, ``jac`` (3n-1, 2n+4) at ``x``; return the sum of squares.

    ``model`` is 0 for model B, 1 for model A. Returns -1.0 if an axis is zero. NumPy twin:
    ``kinematic_objective(b1, d1, phi, eta, a0, pts, model).residuals`` (:mod:`..synthesis`); ``jac`` is its
    derivative, written out by the chain rule through :func:`_rotate` and :func:`_daxis`.
    """
    n = pts.shape[0]
    m = 3 * n - 1
    p = 2 * n + 4
    na = norm3(a0[0], a0[1], a0[2])
    ax, ay, az = a0[0] / na, a0[1] / na, a0[2] / na
    b1x, b1y, b1z = x[0], x[1], x[2]
    d1x, d1y, d1z = x[3], x[4], x[5]
    nb = norm3(b1x, b1y, b1z)
    if not (nb > 0.0):
        return -1.0
    ux, uy, uz = b1x / nb, b1y / nb, b1z / nb
    e1x, e1y, e1z = pts[0, 0], pts[0, 1], pts[0, 2]
    ref = (e1x - d1x) ** 2 + (e1y - d1y) ** 2 + (e1z - d1z) ** 2
    if want_jac:
        for i in range(m):
            for k in range(p):
                jac[i, k] = 0.0
    # j = 1 rows of the unit-sphere equations
    i2 = n - 1
    i3 = 2 * n - 1
    r[i2] = b1x * b1x + b1y * b1y + b1z * b1z - 1.0
    r[i3] = d1x * d1x + d1y * d1y + d1z * d1z - 1.0
    if want_jac:
        jac[i2, 0], jac[i2, 1], jac[i2, 2] = 2.0 * b1x, 2.0 * b1y, 2.0 * b1z
        jac[i3, 3], jac[i3, 4], jac[i3, 5] = 2.0 * d1x, 2.0 * d1y, 2.0 * d1z
    for j in range(1, n):
        ip = 6 + j - 1
        ie = 6 + n - 1 + j - 1
        phi = x[ip]
        eta = x[ie]
        cp, sp = math.cos(phi), math.sin(phi)
        ce, se = math.cos(eta), math.sin(eta)
        bjx, bjy, bjz = _rotate(ax, ay, az, cp, sp, b1x, b1y, b1z)
        if model == 0:
            wx, wy, wz = _rotate(ux, uy, uz, ce, se, d1x, d1y, d1z)
            djx, djy, djz = _rotate(ax, ay, az, cp, sp, wx, wy, wz)
        else:
            ujx, ujy, ujz = bjx / nb, bjy / nb, bjz / nb
            wx, wy, wz = d1x - b1x, d1y - b1y, d1z - b1z
            vx, vy, vz = _rotate(ujx, ujy, ujz, ce, se, wx, wy, wz)
            djx, djy, djz = vx + bjx, vy + bjy, vz + bjz
        ejx, ejy, ejz = pts[j, 0], pts[j, 1], pts[j, 2]
        r1 = (ejx - djx) ** 2 + (ejy - djy) ** 2 + (ejz - djz) ** 2 - ref
        r[j - 1] = r1
        r[i2 + j] = bjx * bjx + bjy * bjy + bjz * bjz - 1.0
        r[i3 + j] = djx * djx + djy * djy + djz * djz - 1.0
        if not want_jac:
            continue
        # d b_j / d phi = a x b_j ; d d_j / d phi, d eta
        tbx, tby, tbz = cross3(ax, ay, az, bjx, bjy, bjz)
        if model == 0:
            ddpx, ddpy, ddpz = cross3(ax, ay, az, djx, djy, djz)
            cx, cy, cz = cross3(ux, uy, uz, wx, wy, wz)
            ddex, ddey, ddez = _rotate(ax, ay, az, cp, sp, cx, cy, cz)
        else:
            ddex, ddey, ddez = cross3(ujx, ujy, ujz, vx, vy, vz)
            tx, ty, tz = cross3(ax, ay, az, ujx, ujy, ujz)
            # [dv/du_j] t + a x b_j, with [dv/du] t = s (t x w) + (1 - c)((u.w) t + u (w.t))
            qx, qy, qz = cross3(tx, ty, tz, wx, wy, wz)
            uw = dot3(ujx, ujy, ujz, wx, wy, wz)
            wt = dot3(wx, wy, wz, tx, ty, tz)
            vv = 1.0 - ce
            ddpx = se * qx + vv * (uw * tx + ujx * wt) + tbx
            ddpy = se * qy + vv * (uw * ty + ujy * wt) + tby
            ddpz = se * qz + vv * (uw * tz + ujz * wt) + tbz
        # The three residual rows that depend on d_j (design, |d_j|) and b_j (|b_j|), by vector-Jacobian products.
        for row in range(3):
            if row == 0:
                gx, gy, gz = 2.0 * (djx - ejx), 2.0 * (djy - ejy), 2.0 * (djz - ejz)
                ir = j - 1
            elif row == 1:
                gx, gy, gz = 2.0 * djx, 2.0 * djy, 2.0 * djz
                ir = i3 + j
            else:
                gx, gy, gz = 2.0 * bjx, 2.0 * bjy, 2.0 * bjz
                ir = i2 + j
                # |b_j|^2: d/db1 = R_phi^T g, d/dphi = g.(a x b_j)
                hx, hy, hz = _rotate(ax, ay, az, cp, -sp, gx, gy, gz)
                jac[ir, 0] += hx
                jac[ir, 1] += hy
                jac[ir, 2] += hz
                jac[ir, ip] += gx * tbx + gy * tby + gz * tbz
                continue
            jac[ir, ip] += gx * ddpx + gy * ddpy + gz * ddpz
            jac[ir, ie] += gx * ddex + gy * ddey + gz * ddez
            hx, hy, hz = _rotate(ax, ay, az, cp, -sp, gx, gy, gz)  # R_phi^T g
            if model == 0:
                # d d_j/d d1 = R_phi R_eta(u) ; d d_j/d b1 = R_phi [dw/du] P / |b1|
                kx, ky, kz = _rotate(ux, uy, uz, ce, -se, hx, hy, hz)
                jac[ir, 3] += kx
                jac[ir, 4] += ky
                jac[ir, 5] += kz
                qx, qy, qz = _daxis((ux, uy, uz), ce, se, (d1x, d1y, d1z), (hx, hy, hz))
                qu = dot3(qx, qy, qz, ux, uy, uz)
                jac[ir, 0] += (qx - qu * ux) / nb
                jac[ir, 1] += (qy - qu * uy) / nb
                jac[ir, 2] += (qz - qu * uz) / nb
            else:
                # d_j = R(u_j, eta)(d1 - b1) + R_phi b1 with u_j = R_phi b1 / |b1|
                kx, ky, kz = _rotate(ujx, ujy, ujz, ce, -se, gx, gy, gz)  # R(u_j, eta)^T g
                jac[ir, 3] += kx
                jac[ir, 4] += ky
                jac[ir, 5] += kz
                qx, qy, qz = _daxis((ujx, ujy, ujz), ce, se, (wx, wy, wz), (gx, gy, gz))
                tx2, ty2, tz2 = _rotate(ax, ay, az, cp, -sp, qx, qy, qz)  # R_phi^T q
                tu = dot3(tx2, ty2, tz2, ux, uy, uz)
                jac[ir, 0] += -kx + hx + (tx2 - tu * ux) / nb
                jac[ir, 1] += -ky + hy + (ty2 - tu * uy) / nb
                jac[ir, 2] += -kz + hz + (tz2 - tu * uz) / nb
        # the reference term -|e1 - d1|^2 of the design equation
        jac[j - 1, 3] += 2.0 * (e1x - d1x)
        jac[j - 1, 4] += 2.0 * (e1y - d1y)
        jac[j - 1, 5] += 2.0 * (e1z - d1z)
    f = 0.0
    for i in range(m):
        f += r[i] * r[i]
    return f


@njit(cache=True, _nrt=False)
def _normal_equations(jac, r, a, g):
    """``a = J^T J`` and ``g = J^T r`` (NumPy twin: ``jac.T @ jac``, ``jac.T @ r``)."""
    m, p = jac.shape
    for k in range(p):
        s = 0.0
        for i in range(m):
            s += jac[i, k] * r[i]
        g[k] = s
        for l in range(k, p):
            s = 0.0
            for i in range(m):
                s += jac[i, k] * jac[i, l]
            a[k, l] = s
            a[l, k] = s


@njit(cache=True, _nrt=False)
def _damped_solve(a, g, mu, chol, h):
    """Solve (a + mu I) h = -g by Cholesky; return False if the matrix is not positive definite.

    NumPy twin: ``h = np.linalg.solve(a + mu * np.eye(p), -g)``.
    """
    p = a.shape[0]
    for i in range(p):
        for j in range(i + 1):
            s = a[i, j] + (mu if i == j else 0.0)
            for k in range(j):
                s -= chol[i, k] * chol[j, k]
            if i == j:
                if not (s > 0.0):
                    return False
                chol[i, i] = math.sqrt(s)
            else:
                chol[i, j] = s / chol[j, j]
    for i in range(p):  # forward: L y = -g
        s = -g[i]
        for k in range(i):
            s -= chol[i, k] * h[k]
        h[i] = s / chol[i, i]
    for i in range(p - 1, -1, -1):  # back: L^T h = y
        s = h[i]
        for k in range(i + 1, p):
            s -= chol[k, i] * h[k]
        h[i] = s / chol[i, i]
    return True


@njit(cache=True, _nrt=False)
def lm_solve(x, a0, pts, model, max_iter, f_stop, work):
    """Levenberg-Marquardt (Madsen-Nielsen damping update) from ``x``, in place; returns (f, iterations, status).

    Iterates until the sum of squares is below ``f_stop``, the step is negligible, or ``max_iter``. The damping
    ``mu I`` also makes the normal equations of this under-determined problem (rank <= 8 for model B against
    2n + 4 unknowns) positive definite; for ``mu -> 0`` the step tends to the minimum-norm Gauss-Newton step.
    Each step is ``h = solve(J^T J + mu I, -J^T r)``, taken when it lowers the sum of squares. ``work`` holds the
    scratch arrays (r, jac, r2, jac2, a, g, chol, h, xn) of :func:`solve_batch`.
    """
    r, jac, r2, jac2, a, g, chol, h, xn = work
    p = x.shape[0]
    f = residual_jacobian(x, a0, pts, model, r, jac, True)
    if not (f >= 0.0) or not math.isfinite(f):
        return f, 0, STATUS_BAD
    _normal_equations(jac, r, a, g)
    amax = 0.0
    for k in range(p):
        amax = max(amax, a[k, k])
    mu = 1e-3 * (amax if amax > 0.0 else 1.0)
    nu = 2.0
    it = 0
    while it < max_iter:
        if f <= f_stop:
            return f, it, STATUS_TARGET
        it += 1
        if not _damped_solve(a, g, mu, chol, h):
            mu *= nu
            nu *= 2.0
            continue
        hn = 0.0
        xn2 = 0.0
        for k in range(p):
            hn += h[k] * h[k]
            xn2 += x[k] * x[k]
            xn[k] = x[k] + h[k]
        if math.sqrt(hn) <= 1e-15 * (math.sqrt(xn2) + 1e-15):
            return f, it, STATUS_STALLED
        fn = residual_jacobian(xn, a0, pts, model, r2, jac2, True)
        pred = 0.0
        for k in range(p):
            pred += h[k] * (mu * h[k] - g[k])
        if fn >= 0.0 and math.isfinite(fn) and pred > 0.0 and fn < f:
            rho = (f - fn) / pred
            for k in range(p):
                x[k] = xn[k]
            for i in range(r.shape[0]):
                r[i] = r2[i]
                for k in range(p):
                    jac[i, k] = jac2[i, k]
            f = fn
            _normal_equations(jac, r, a, g)
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
        else:
            mu *= nu
            nu *= 2.0
            if mu > 1e30:
                return f, it, STATUS_STALLED
    return f, it, STATUS_MAX_ITER


@njit(cache=True)
def solve_batch(starts, a0, pts, model, max_iter, f_stop):
    """Run :func:`lm_solve` from every row of ``starts``; return (solutions, objectives, iterations, statuses)."""
    ns, p = starts.shape
    m = 3 * pts.shape[0] - 1
    xs = starts.copy()
    fo = np.empty(ns)
    iters = np.empty(ns, dtype=np.int64)
    status = np.empty(ns, dtype=np.int64)
    r = np.empty(m)
    r2 = np.empty(m)
    jac = np.empty((m, p))
    jac2 = np.empty((m, p))
    a = np.empty((p, p))
    g = np.empty(p)
    chol = np.empty((p, p))
    h = np.empty(p)
    xn = np.empty(p)
    x = np.empty(p)
    work = (r, jac, r2, jac2, a, g, chol, h, xn)
    for s in range(ns):
        for k in range(p):
            x[k] = starts[s, k]
        f, it, st = lm_solve(x, a0, pts, model, max_iter, f_stop, work)
        for k in range(p):
            xs[s, k] = x[k]
        fo[s] = f
        iters[s] = it
        status[s] = st
    return xs, fo, iters, status
