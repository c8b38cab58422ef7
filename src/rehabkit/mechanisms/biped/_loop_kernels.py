"""Compiled loop components of the biped: the equations plant (RK4), the joint sensor, PD + gravity, the supervisor.

The parameter and work types are in :mod:`rehabkit.mechanisms.biped.simulation`; the component
signatures are those of :mod:`rehabkit.sim.loop`. :func:`advance_biped` binds them for the
equations model; the MuJoCo plant's kernel is in :mod:`rehabkit.multibody._biped_kernels`.
"""

from __future__ import annotations

import math

from numba import njit

from rehabkit.control._kernels import pd_gravity_torque_into
from rehabkit.mechanisms.biped import _dynamics_kernels as gen
from rehabkit.sim._loop_kernels import advance, ramp_stop
from rehabkit.sim.safety import StopReason

__all__ = [
    "acceleration",
    "accelerations_batch",
    "biped_plant_step",
    "joint_sensor",
    "biped_pd_controller",
    "biped_supervisor",
    "advance_biped",
]


@njit(cache=True, _nrt=False)
def acceleration(x, tau, theta, extra_inertia, extra_damping, dyn, xdot):
    """``xdot = (q', q'')`` of the plant at ``x = (q, q')`` under joint torques ``tau``; returns 0 or a code.

    ``(M(q) + D_J) q'' = tau - C q' - g - D_B q'`` solved leg by leg (each leg's 3x3 block is SPD);
    ``dyn`` is a :class:`~rehabkit.mechanisms.biped.simulation.DynamicsWork`.
    """
    M, h, g = dyn.M, dyn.h, dyn.g
    q, qd = x[:6], x[6:]
    status = gen.dynamics_terms_into(q, qd, theta, M, h, g)
    if status != 0:
        return status
    qdd = xdot[6:]
    for i in range(6):
        M[i, i] += extra_inertia[i]
        qdd[i] = tau[i] - h[i] - g[i] - extra_damping[i] * qd[i]
        xdot[i] = qd[i]
    if not (gen.solve_leg_spd(M, 0, qdd, qdd) and gen.solve_leg_spd(M, 3, qdd, qdd)):
        return 2
    return 0


@njit(cache=True)
def accelerations_batch(states, tau, theta, extra_j, extra_b, dyn, out):
    """:func:`acceleration` at each row of ``states`` (n, 12) under ``tau`` (n, 6), into ``out`` (n, 12)."""
    for k in range(states.shape[0]):
        acceleration(states[k], tau[k], theta, extra_j, extra_b, dyn, out[k])


@njit(cache=True, _nrt=False)
def biped_plant_step(t, dt, x, u, params, work, aux):
    """RK4 over ``dt`` in ``params.substeps`` steps with the command ``u`` held; ``aux[0]`` = 0 or a failure code."""
    p = params
    tau, k, xs = work.tau, work.stages, work.scratch
    for i in range(6):
        tau[i] = p.input_gain[i] * u[i]
    h = dt / p.substeps
    for _ in range(p.substeps):
        for stage in range(4):
            if stage == 0:
                for i in range(12):
                    xs[i] = x[i]
            else:
                c = 0.5 * h if stage < 3 else h
                for i in range(12):
                    xs[i] = x[i] + c * k[stage - 1, i]
            status = acceleration(xs, tau, p.theta, p.extra_inertia, p.extra_damping, work.dyn, k[stage])
            if status != 0:
                aux[0] = float(status)
                return
        for i in range(12):
            x[i] += h / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
    aux[0] = 0.0


@njit(cache=True, _nrt=False)
def joint_sensor(t, x, params, work, y):
    """Joint angles and rates as they are (the thesis's simulator measures them exactly)."""
    for i in range(12):
        y[i] = x[i]
    return 0


@njit(cache=True, _nrt=False)
def biped_pd_controller(t, y, ref, params, work, u):
    """PD + gravity compensation; ``u = tau * out_gain`` clamped to ``+-u_limit`` (torques, or volts for M2).

    ``ref`` = (q_d (6), q_d' (6), q_d'' (6)).
    """
    p = params
    g, tau = work.g, work.tau
    q, qd = y[:6], y[6:]
    gen.gravity_vector_into(q, p.theta, g)
    pd_gravity_torque_into(q, qd, ref[:6], ref[6:12], p.kp, p.kv, p.law, g, tau)
    for i in range(6):
        v = tau[i] * p.out_gain[i]
        if v > p.u_limit[i]:
            v = p.u_limit[i]
        elif v < -p.u_limit[i]:
            v = -p.u_limit[i]
        u[i] = v


@njit(cache=True, _nrt=False)
def biped_supervisor(t, y, status, u, ref, aux, params, work):
    """Stop when the plant failed or the state is not finite, or a joint left its limits by the margin."""
    if aux[0] != 0.0:
        return StopReason.STATE_INVALID
    for i in range(12):
        if not math.isfinite(y[i]):
            return StopReason.STATE_INVALID
    for i in range(6):
        if y[i] < params.lower[i] or y[i] > params.upper[i]:
            return StopReason.JOINT_LIMIT
    return StopReason.NONE


@njit(cache=True, _nrt=False, nogil=True)
def advance_biped(model, data, ticks):
    """The biped's loop on the equations model (see :func:`rehabkit.sim._loop_kernels.advance`)."""
    return advance(biped_plant_step, joint_sensor, biped_pd_controller, biped_supervisor, ramp_stop, model, data,
                   ticks)  # fmt: skip
