"""Compiled MuJoCo plant of the biped and its loop kernel (the parameters: :mod:`rehabkit.multibody.biped`)."""

from __future__ import annotations

import math

from numba import njit

from rehabkit.mechanisms.biped._loop_kernels import biped_pd_controller, biped_supervisor, joint_sensor
from rehabkit.multibody._engine_kernels import call_mj_step
from rehabkit.sim._loop_kernels import advance, ramp_stop

__all__ = ["mujoco_biped_plant_step", "advance_mujoco_biped"]


@njit(cache=True, _nrt=False)
def mujoco_biped_plant_step(t, dt, x, u, params, work, aux):
    """One control period on MuJoCo: joint torques ``u`` held for ``substeps`` RK4 steps; ``x`` = (q, q')."""
    p = params
    for i in range(6):
        p.ctrl[i] = u[i]
    for _ in range(p.substeps):
        call_mj_step(p.step, p.model, p.data)
    ok = True
    for i in range(6):
        x[i] = p.qpos[p.qadr[i]]
        x[6 + i] = p.qvel[p.qadr[i]]
        if not (math.isfinite(x[i]) and math.isfinite(x[6 + i])):
            ok = False
    aux[0] = 0.0 if ok else 3.0


@njit(cache=True, _nrt=False, nogil=True)
def advance_mujoco_biped(model, data, ticks):
    """The biped's loop on the MuJoCo plant."""
    return advance(mujoco_biped_plant_step, joint_sensor, biped_pd_controller, biped_supervisor, ramp_stop, model, data,
                   ticks)  # fmt: skip
