"""Compiled control laws, inlined into the loop components of the mechanisms.

Each is the hand-expanded form of a readable NumPy function in the public modules, which a test
holds it against: :func:`backstepping_voltage` and :func:`saturate`
(:mod:`rehabkit.control.backstepping`), :func:`eso_step` (:mod:`rehabkit.control.observers`),
:func:`pd_gravity_torque_into` (:mod:`rehabkit.control.pd`).
"""

from __future__ import annotations

from numba import njit

__all__ = ["backstepping_voltage", "saturate", "eso_step", "observer3_step", "pd_gravity_torque_into"]


@njit(cache=True, inline="always")
def backstepping_voltage(x1, x2_hat, phi_hat, r, r_dot, r_ddot, k1, k2, input_gain):
    """Command of eq. (6.23) with estimated velocity and disturbance (unsaturated)."""
    z1 = x1 - r
    z1_dot = x2_hat - r_dot
    z2 = x2_hat + k1 * z1 - r_dot
    return -(k2 * z2 + z1 + phi_hat + k1 * z1_dot - r_ddot) / input_gain


@njit(cache=True, inline="always")
def saturate(value, limit):
    """Clamp ``value`` to ``[-limit, limit]``."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value


@njit(cache=True, inline="always")
def eso_step(z, ad, bd, x1, u):
    """Advance the observer state ``z`` (4,) in place over one period with ``x1`` and ``u`` held."""
    n0 = ad[0, 0] * z[0] + ad[0, 1] * z[1] + ad[0, 2] * z[2] + ad[0, 3] * z[3] + bd[0, 0] * x1 + bd[0, 1] * u
    n1 = ad[1, 0] * z[0] + ad[1, 1] * z[1] + ad[1, 2] * z[2] + ad[1, 3] * z[3] + bd[1, 0] * x1 + bd[1, 1] * u
    n2 = ad[2, 0] * z[0] + ad[2, 1] * z[1] + ad[2, 2] * z[2] + ad[2, 3] * z[3] + bd[2, 0] * x1 + bd[2, 1] * u
    n3 = ad[3, 0] * z[0] + ad[3, 1] * z[1] + ad[3, 2] * z[2] + ad[3, 3] * z[3] + bd[3, 0] * x1 + bd[3, 1] * u
    z[0], z[1], z[2], z[3] = n0, n1, n2, n3


@njit(cache=True, inline="always")
def observer3_step(z, ad, bd, x1, u):
    """Advance a third-order observer's state ``z`` (3,) in place over one period with ``x1`` and ``u`` held
    (:func:`rehabkit.control.observers.discretize_disturbance_observer`; readable form ``ad @ z + bd @ [x1, u]``)."""
    n0 = ad[0, 0] * z[0] + ad[0, 1] * z[1] + ad[0, 2] * z[2] + bd[0, 0] * x1 + bd[0, 1] * u
    n1 = ad[1, 0] * z[0] + ad[1, 1] * z[1] + ad[1, 2] * z[2] + bd[1, 0] * x1 + bd[1, 1] * u
    n2 = ad[2, 0] * z[0] + ad[2, 1] * z[1] + ad[2, 2] * z[2] + bd[2, 0] * x1 + bd[2, 1] * u
    z[0], z[1], z[2] = n0, n1, n2


@njit(cache=True, inline="always")
def pd_gravity_torque_into(q, qd, q_ref, qd_ref, kp, kv, law, gravity, tau):
    """``tau[i] = Kp_i (q_d - q)_i + Kv_i (qd_d_i - qd_i or -qd_i) + g_i(q)``, law (2.79) (0) or (4.3) (1)."""
    for i in range(q.shape[0]):
        damping = (qd_ref[i] - qd[i]) if law == 0 else -qd[i]
        tau[i] = kp[i] * (q_ref[i] - q[i]) + kv[i] * damping + gravity[i]
