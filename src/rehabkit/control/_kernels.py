"""Compiled control laws, inlined into the loop components of the mechanisms.

Each is the hand-expanded form of a readable NumPy function in the public modules, which a test
holds it against: :func:`backstepping_voltage` and :func:`saturate`
(:mod:`rehabkit.control.backstepping`), :func:`eso_step` (:mod:`rehabkit.control.observers`),
:func:`pd_gravity_torque_into` (:mod:`rehabkit.control.pd`), :func:`admittance_step`
(:mod:`rehabkit.control.admittance`).
"""

from __future__ import annotations

from numba import njit

__all__ = [
    "backstepping_voltage",
    "saturate",
    "eso_step",
    "observer3_step",
    "pd_gravity_torque_into",
    "admittance_step",
]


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


@njit(cache=True, inline="always")
def admittance_step(p, state, memory, command, angles, phase, tau):
    """One period of the admittance law (:func:`rehabkit.control.admittance.admittance_step`, its readable twin):
    ``p`` an :class:`~rehabkit.control.admittance.AdmittanceParams`, ``state``/``memory``/``command`` the arrays of
    an :class:`~rehabkit.control.admittance.AdmittanceState`, ``angles`` (3,) the programme's at ``phase``, ``tau``
    (3,) the patient's estimated torque. Writes ``command`` (3, 3): angles, rates, accelerations."""
    flag = state[0]
    mode = p.mode
    seen = state[20]
    idx = -1
    if mode == 1 and flag == 0.0 and p.cycle_start <= phase < p.end_tick:
        idx = int(phase - p.cycle_start) % p.cycle_ticks
    learn = idx >= 0 and idx != int(state[10])
    for i in range(3):
        a = angles[i]
        rate = (a - state[14 + i]) / p.dt if seen >= 1.0 else 0.0
        accel = (rate - state[17 + i]) / p.dt if seen >= 2.0 else 0.0
        state[14 + i] = a
        state[17 + i] = rate
        state[11 + i] = 0.0
        b = p.bounds
        if b[0, i] == 0.0 or flag == 2.0:
            command[0, i] = a
            command[1, i] = rate
            command[2, i] = accel
            continue
        if mode == 3:
            a0, a1, a2 = b[5, i], 0.0, 0.0
        else:
            a0, a1, a2 = a, rate, accel
        d = state[1 + i]
        v = state[4 + i]
        if flag == 1.0:
            force = -p.fade_stiffness * d - p.fade_damping * v
        else:
            force = tau[i] - p.stiffness * d - p.damping * v
            if idx >= 0:
                assist = memory[idx, i]
                force += assist
                if learn:
                    memory[idx, i] = p.forgetting * assist - p.learning_gain * d
                state[11 + i] = assist
            if mode == 3:
                psi = a0 + d
                if psi > b[2, i]:
                    force -= p.edge_stiffness * (psi - b[2, i]) + p.edge_damping * max(v, 0.0)
                elif psi < b[1, i]:
                    force -= p.edge_stiffness * (psi - b[1, i]) + p.edge_damping * min(v, 0.0)
        acc = force / p.inertia
        v = v + acc * p.dt
        d = d + v * p.dt
        psi = a0 + d
        if psi > b[4, i] or psi < b[3, i]:
            d = min(b[4, i], max(b[3, i], psi)) - a0
            v = 0.0
            acc = 0.0
        state[1 + i] = d
        state[4 + i] = v
        state[7 + i] = acc
        command[0, i] = a0 + d
        command[1, i] = a1 + v
        command[2, i] = a2 + acc
    state[20] = min(seen + 1.0, 2.0)
    if learn:
        state[10] = float(idx)
