"""Backstepping position control of a second-order actuator, eq. (6.23) of the ankle thesis.

For ``x1' = x2``, ``x2' = Phi + g u`` (g = beta/J_eq) and a reference
``(r, r', r'')``: ``z1 = x1 - r``, virtual control ``gamma = -k1 z1 + r'``
(6.18), ``z2 = x2 - gamma``, and

    u = -(1/g) [k2 z2 + z1 + Phi_hat + k1 z1' - r'']                      (6.23)

which makes ``z1' = -k1 z1 + z2``, ``z2' = -z1 - k2 z2 + (Phi - Phi_hat)``.
With the extended state observer, x2 is replaced by its estimate y2 and Phi
by eta1 (spec §10.3): ``z1' = y2 - r'``, ``z2 = y2 + k1 z1 - r'``.
"""

from __future__ import annotations

from numba import njit

__all__ = ["backstepping_voltage", "saturate"]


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
