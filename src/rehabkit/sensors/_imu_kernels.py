"""Compiled kernels of the platform IMU: the MPU-6050's registers, the motion it senses, the attitude filter.

The readable forms and the parameter types are in :mod:`rehabkit.sensors.imu` (the device) and
:mod:`rehabkit.sensors.attitude` (the filter); ``tests/sensors/test_imu_kernels.py`` holds each kernel
against them. Everything here is compiled without numba's runtime and allocates nothing.

* :func:`imu_sample`: one sample of the output registers for a motion (the offsets, the first-order
  low-pass of the DLPF, white noise of the datasheet's density, rounding and 16-bit saturation), with its
  own random generator (SplitMix64 and Box-Muller, its state in the work) so that a run reproduces bit
  for bit whatever else runs in the process;
* :func:`motion_from_poses`: the angular velocity and the specific force at a point of a body turning
  about a fixed point, from its last three orientations (finite differences over the sample period);
* :func:`attitude_update`: the explicit complementary filter of Mahony, Hamel and Pflimlin (2008) on a
  quaternion: the gyroscope integrated, the accelerometer's gravity correcting the tilt, an external
  reference (the encoders) the one axis gravity does not show.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rehabkit.core._kernels import cross3, norm3

__all__ = [
    "uniform",
    "normal",
    "imu_sample",
    "rotation_into",
    "motion_from_poses",
    "attitude_update",
    "quaternion_to_matrix",
    "rotation_angle",
    "attitude_series",
    "imu_calibrate",
    "pose_rotation_into",
    "rotation_errors",
    "imu_series",
]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)


@njit(cache=True, inline="always")
def uniform(state):
    """A uniform number in (0, 1) from the SplitMix64 generator whose state is ``state[0]`` (uint64)."""
    state[0] += _GOLDEN
    z = state[0]
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    z = z ^ (z >> _S31)
    return (float(z >> _S11) + 0.5) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def normal(state):
    """A standard normal number (Box-Muller, one of each pair: simple and reproducible)."""
    u1 = uniform(state)
    u2 = uniform(state)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True, inline="always")
def _count(value, lsb):
    c = np.rint(value / lsb)
    if c > 32767.0:
        return 32767.0
    if c < -32768.0:
        return -32768.0
    return c


@njit(cache=True, inline="always")
def imu_sample(omega, force, p, filt, rng, counts):
    """The registers of one sample: ``counts`` (6,) = gyro X, Y, Z then accel X, Y, Z (counts, as floats).

    ``omega`` and ``force`` (3,) are the body's angular velocity and the specific force ``a - g`` in the
    sensor's frame (SI); ``p`` an :class:`~rehabkit.sensors.imu.ImuParams`; ``filt`` (6,) the low-pass's
    state (NaN before the first sample: it starts settled); ``rng`` (1,) uint64 the generator's state.
    The noise is drawn after the filter, gyroscope first (as :meth:`Mpu6050.counts_from_series`), both numbers
    of each Box-Muller pair used.
    """
    a = p.filter_coefficient
    for i in range(6):
        x = omega[i] + p.gyro_offset[i] if i < 3 else force[i - 3] + p.accel_offset[i - 3]
        if math.isnan(filt[i]):
            filt[i] = x
        else:
            filt[i] += a * (x - filt[i])
    for i in range(0, 6, 2):  # Box-Muller gives the noise in pairs: (gyro X, Y), (gyro Z, accel X), (accel Y, Z)
        v0, v1 = filt[i], filt[i + 1]
        if p.noise != 0.0:
            radius = math.sqrt(-2.0 * math.log(uniform(rng)))
            angle = 2.0 * math.pi * uniform(rng)
            v0 += radius * math.cos(angle) * (p.gyro_noise_std if i < 3 else p.accel_noise_std)
            v1 += radius * math.sin(angle) * (p.gyro_noise_std if i + 1 < 3 else p.accel_noise_std)
        counts[i] = _count(v0, p.gyro_lsb if i < 3 else p.accel_lsb)
        counts[i + 1] = _count(v1, p.gyro_lsb if i + 1 < 3 else p.accel_lsb)


@njit(cache=True, inline="always")
def rotation_into(mode, a, b, out):
    """The platform's rotation for the mode's two angles into ``out`` (3, 3).

    Mode 1: ``R = R_y(b) R_x(a)`` (a = psi_x, b = psi_y); mode 2: ``R = R_y(a) R_z(b)`` (a = psi_y, b = psi_z).
    """
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    if mode == 1:
        out[0, 0], out[0, 1], out[0, 2] = cb, sb * sa, sb * ca
        out[1, 0], out[1, 1], out[1, 2] = 0.0, ca, -sa
        out[2, 0], out[2, 1], out[2, 2] = -sb, cb * sa, cb * ca
    else:
        out[0, 0], out[0, 1], out[0, 2] = ca * cb, -ca * sb, sa
        out[1, 0], out[1, 1], out[1, 2] = sb, cb, 0.0
        out[2, 0], out[2, 1], out[2, 2] = -sa * cb, sa * sb, ca


@njit(cache=True, inline="always")
def _rate_between(ra, rb, h, i):
    """Component ``i`` of the body-frame angular velocity turning ``ra`` into ``rb`` over ``h``: the skew part
    of ``ra^T rb`` over ``h`` (``sin(w h)/h``, second order in ``w h``)."""
    j, k = (i + 1) % 3, (i + 2) % 3
    m_kj = ra[0, k] * rb[0, j] + ra[1, k] * rb[1, j] + ra[2, k] * rb[2, j]
    m_jk = ra[0, j] * rb[0, k] + ra[1, j] * rb[1, k] + ra[2, j] * rb[2, k]
    return (m_kj - m_jk) / (2.0 * h)


@njit(cache=True, inline="always")
def motion_from_poses(r0, r1, r2, point, gravity, h, omega, force):
    """Angular velocity and specific force at ``point`` (body frame) of a body turning about a fixed point.

    ``r0, r1, r2`` (3, 3) are its orientations one sample period ``h`` apart, the newest last. The angular
    velocity in the body frame is the newest's, extrapolated to second order from the rotations over the two
    periods (``1.5 w_12 - 0.5 w_01``, each the skew part of ``r^T r'``); the point's acceleration is the second
    difference of ``R point`` over the three (a period old), and the specific force ``R2^T (a - g)``.
    """
    for i in range(3):
        omega[i] = 1.5 * _rate_between(r1, r2, h, i) - 0.5 * _rate_between(r0, r1, h, i)
    for i in range(3):
        p0 = r0[i, 0] * point[0] + r0[i, 1] * point[1] + r0[i, 2] * point[2]
        p1 = r1[i, 0] * point[0] + r1[i, 1] * point[1] + r1[i, 2] * point[2]
        p2 = r2[i, 0] * point[0] + r2[i, 1] * point[1] + r2[i, 2] * point[2]
        force[i] = (p2 - 2.0 * p1 + p0) / (h * h) - gravity[i]  # world frame for now
    f0, f1, f2 = force[0], force[1], force[2]
    for i in range(3):
        force[i] = r2[0, i] * f0 + r2[1, i] * f1 + r2[2, i] * f2


@njit(cache=True, inline="always")
def quaternion_to_matrix(q, out):
    """The rotation (body to world) of the unit quaternion ``q`` = (w, x, y, z) into ``out`` (3, 3)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, inline="always")
def rotation_angle(a, b):
    """The angle (rad) of the rotation between ``a`` and ``b`` (3, 3): of ``a^T b``, accurate near zero."""
    tr = 0.0
    s0 = s1 = s2 = 0.0
    for i in range(3):
        tr += a[0, i] * b[0, i] + a[1, i] * b[1, i] + a[2, i] * b[2, i]
    for i in range(3):  # vee of the skew part of a^T b, times two
        j, k = (i + 1) % 3, (i + 2) % 3
        v = (a[0, k] * b[0, j] + a[1, k] * b[1, j] + a[2, k] * b[2, j]) - (
            a[0, j] * b[0, k] + a[1, j] * b[1, k] + a[2, j] * b[2, k]
        )
        if i == 0:
            s0 = v
        elif i == 1:
            s1 = v
        else:
            s2 = v
    return math.atan2(0.5 * norm3(s0, s1, s2), 0.5 * (tr - 1.0))


@njit(cache=True, inline="always")
def attitude_update(q, omega, force, up, correction, p, h):
    """One step of the explicit complementary filter: the quaternion ``q`` (body to world) over ``h``.

    ``omega`` (3,) the gyroscope's rate with its calibrated bias removed (rad/s), ``force`` (3,) the
    accelerometer's specific force with its offset removed (m/s^2), both in the body frame; ``up`` (3,) the
    world's up direction; ``correction`` (3,) a world-frame rotation (rad) by which an external reference
    says the estimate is off (only its component along ``up`` is used: the axis gravity does not show).
    ``p`` an :class:`~rehabkit.sensors.attitude.FilterParams`: the correction gains ``kp`` (gravity) and
    ``k_reference`` (1/s) and the gate: the accelerometer corrects only when the magnitude of its force is
    within ``gate`` of ``gravity`` (otherwise it measures the body's own acceleration as much as gravity).
    Mahony's correction ``kp (a x v)``, ``v = R^T up`` the estimated up direction in the body, turns the
    estimate's up toward the measured one. Returns True when the accelerometer corrected.
    """
    r00 = 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3])
    r01 = 2.0 * (q[1] * q[2] - q[0] * q[3])
    r02 = 2.0 * (q[1] * q[3] + q[0] * q[2])
    r10 = 2.0 * (q[1] * q[2] + q[0] * q[3])
    r11 = 1.0 - 2.0 * (q[1] * q[1] + q[3] * q[3])
    r12 = 2.0 * (q[2] * q[3] - q[0] * q[1])
    r20 = 2.0 * (q[1] * q[3] - q[0] * q[2])
    r21 = 2.0 * (q[2] * q[3] + q[0] * q[1])
    r22 = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])
    # the estimated up in the body: R^T up
    v0 = r00 * up[0] + r10 * up[1] + r20 * up[2]
    v1 = r01 * up[0] + r11 * up[1] + r21 * up[2]
    v2 = r02 * up[0] + r12 * up[1] + r22 * up[2]
    w0, w1, w2 = omega[0], omega[1], omega[2]
    magnitude = norm3(force[0], force[1], force[2])
    corrected = abs(magnitude - p.gravity) <= p.gate * p.gravity
    if corrected:
        e0, e1, e2 = cross3(force[0] / magnitude, force[1] / magnitude, force[2] / magnitude, v0, v1, v2)
        w0 += p.kp * e0
        w1 += p.kp * e1
        w2 += p.kp * e2
    along = correction[0] * up[0] + correction[1] * up[1] + correction[2] * up[2]
    if along != 0.0:  # the reference's turn about up, into the body: k R^T (along up)
        w0 += p.k_reference * along * v0
        w1 += p.k_reference * along * v1
        w2 += p.k_reference * along * v2
    angle = norm3(w0, w1, w2) * h
    if angle > 0.0:
        s = math.sin(0.5 * angle) / (angle / h)
        c = math.cos(0.5 * angle)
        d0, d1, d2 = w0 * s, w1 * s, w2 * s
        qw, qx, qy, qz = q[0], q[1], q[2], q[3]
        q[0] = qw * c - qx * d0 - qy * d1 - qz * d2
        q[1] = qw * d0 + qx * c + qy * d2 - qz * d1
        q[2] = qw * d1 - qx * d2 + qy * c + qz * d0
        q[3] = qw * d2 + qx * d1 - qy * d0 + qz * c
        n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        for i in range(4):
            q[i] /= n
    return corrected


@njit(cache=True)
def attitude_series(q, gyro, force, up, p, h, out):
    """:func:`attitude_update` over a series (n, 3) of rates and forces; ``out`` (n, 4) the estimates."""
    none = np.zeros(3)
    for k in range(gyro.shape[0]):
        attitude_update(q, gyro[k], force[k], up, none, p, h)
        for i in range(4):
            out[k, i] = q[i]


@njit(cache=True)
def imu_calibrate(p, filt, rng, counts, rot, gravity, n, bias):
    """Calibrate at rest: ``n`` samples of a still body at orientation ``rot``; ``bias`` (6,) = the gyroscope's
    mean rate and the accelerometer's mean less the specific force of rest, ``-rot^T gravity`` (SI)."""
    omega = np.zeros(3)
    force = np.zeros(3)
    for i in range(3):
        force[i] = -(rot[0, i] * gravity[0] + rot[1, i] * gravity[1] + rot[2, i] * gravity[2])
    total = np.zeros(6)
    for _ in range(n):
        imu_sample(omega, force, p, filt, rng, counts)
        for i in range(6):
            total[i] += counts[i]
    for i in range(6):
        mean = total[i] / n * (p.gyro_lsb if i < 3 else p.accel_lsb)
        bias[i] = mean if i < 3 else mean - force[i - 3]


@njit(cache=True, inline="always")
def pose_rotation_into(psi_x, psi_y, psi_z, out):
    """``R_y(psi_y) R_x(psi_x) R_z(psi_z)`` into ``out`` (3, 3): the ankle platform's rotation in either mode."""
    cx, sx, cy, sy, cz, sz = (math.cos(psi_x), math.sin(psi_x), math.cos(psi_y), math.sin(psi_y), math.cos(psi_z),
                              math.sin(psi_z))  # fmt: skip
    out[0, 0], out[0, 1], out[0, 2] = cy * cz + sy * sx * sz, sy * sx * cz - cy * sz, sy * cx
    out[1, 0], out[1, 1], out[1, 2] = cx * sz, cx * cz, -sx
    out[2, 0], out[2, 1], out[2, 2] = cy * sx * sz - sy * cz, sy * sz + cy * sx * cz, cy * cx


@njit(cache=True)
def rotation_errors(a, b, out):
    """``out[n]``: the angle (rad) between the platform poses ``a[n]`` and ``b[n]`` (psi_x, psi_y, psi_z)."""
    ra = np.empty((3, 3))
    rb = np.empty((3, 3))
    for n in range(a.shape[0]):
        pose_rotation_into(a[n, 0], a[n, 1], a[n, 2], ra)
        pose_rotation_into(b[n, 0], b[n, 1], b[n, 2], rb)
        out[n] = rotation_angle(ra, rb)


@njit(cache=True)
def imu_series(omega, force, p, filt, rng, out):
    """:func:`imu_sample` over a series (n, 3) of rates and forces; ``out`` (n, 6) the registers."""
    counts = np.empty(6)
    for k in range(omega.shape[0]):
        imu_sample(omega[k], force[k], p, filt, rng, counts)
        for i in range(6):
            out[k, i] = counts[i]
