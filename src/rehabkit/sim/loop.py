"""A fixed-rate control loop with zero-order hold, compiled, deterministic, every signal recorded.

Each tick k at ``t_k = k dt``:

1. the **sensor** reads the plant state ``x`` into the measurement ``y`` and
   reports a status (0 valid, otherwise a fault code: the reading is missing
   or absurd);
2. the **controller** computes the command ``u`` from ``y`` and the
   reference row ``references[k]``, updating its own state (an observer);
3. the **supervisor** checks the tick (measurement, command, reference,
   plant signals) and returns 0 or a stop reason;
4. everything is recorded;
5. the **plant** advances its state over ``[t_k, t_k + dt]`` with ``u`` held
   (zero-order hold), with whatever integrator it owns, and writes its
   auxiliary signals (loads, derived quantities) for the next tick.

When the supervisor stops the run, the command ramps linearly from its value
at the stop to zero over ``ramp_ticks`` ticks (the controller is bypassed),
then the loop ends. The recording holds every tick up to the last.

The components are numba-compiled functions passed as arguments, each with
its parameters (a tuple or array) and mutable state (arrays). They must not
allocate: compile them with ``@njit(cache=True, _nrt=False)``. Without the
runtime, passing arrays and tuples of arrays costs no reference counting
(atomic increments and decrements that otherwise took two thirds of the
ankle loop's time); a component that allocates then fails to compile instead
of slowing down.

* ``plant_step(t, dt, x, u, params, work, aux)``
* ``sensor(t, x, params, y) -> int``
* ``controller(t, y, ref, params, state, u)``
* ``supervisor(t, y, status, u, ref, aux, params, state) -> int``

A reason code is a small positive integer whose meaning the caller defines.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["run_fixed_rate"]


def run_fixed_rate(
    n_ticks,
    dt,
    ramp_ticks,
    plant_step,
    plant_params,
    plant_work,
    x,
    aux,
    sensor,
    sensor_params,
    y,
    controller,
    controller_params,
    controller_state,
    u,
    supervisor,
    supervisor_params,
    supervisor_state,
    references,
    rec_x,
    rec_y,
    rec_u,
    rec_aux,
    rec_status,
):
    """Run up to ``n_ticks`` ticks; returns ``(ticks_recorded, stop_reason, stop_tick)``.

    ``x``, ``aux``, ``y``, ``u`` are the initial plant state, plant signals,
    measurement and command, updated in place. ``rec_*`` are preallocated
    ``(n_ticks, dim)`` arrays (``rec_status`` ``(n_ticks,)``) filled tick by
    tick. ``stop_reason`` is 0 when the run completed.
    """
    for name, rec in (("rec_x", rec_x), ("rec_y", rec_y), ("rec_u", rec_u), ("rec_aux", rec_aux),
                      ("rec_status", rec_status), ("references", references)):  # fmt: skip
        if rec.shape[0] < n_ticks:
            raise ValueError(f"{name} has {rec.shape[0]} rows, fewer than the {n_ticks} ticks")
    return _run_kernel(n_ticks, dt, ramp_ticks, plant_step, plant_params, plant_work, x, aux, sensor,
                       sensor_params, y, controller, controller_params, controller_state, u, supervisor,
                       supervisor_params, supervisor_state, references, rec_x, rec_y, rec_u, rec_aux,
                       rec_status, np.zeros(u.shape[0]))  # fmt: skip


# Not cached: numba's cache keys a function that takes other compiled functions
# as arguments by their dispatcher objects, and loading such an entry in a
# later process can fail ("underlying object has vanished"). The components
# themselves are cached; this driver compiles in about a second per process. It releases the GIL, so
# runs in different threads (the console's jobs) proceed in parallel.
@njit(cache=False, _nrt=False, nogil=True)
def _run_kernel(
    n_ticks,
    dt,
    ramp_ticks,
    plant_step,
    plant_params,
    plant_work,
    x,
    aux,
    sensor,
    sensor_params,
    y,
    controller,
    controller_params,
    controller_state,
    u,
    supervisor,
    supervisor_params,
    supervisor_state,
    references,
    rec_x,
    rec_y,
    rec_u,
    rec_aux,
    rec_status,
    u_stop,
):
    """The compiled loop of :func:`run_fixed_rate`; ``u_stop`` is scratch of the command's size."""
    stop_reason = 0
    stop_tick = -1
    for k in range(n_ticks):
        t = k * dt
        status = sensor(t, x, sensor_params, y)
        if stop_reason == 0:
            controller(t, y, references[k], controller_params, controller_state, u)
            reason = supervisor(t, y, status, u, references[k], aux, supervisor_params, supervisor_state)
            if reason != 0:
                stop_reason = reason
                stop_tick = k
                for i in range(u.shape[0]):
                    u_stop[i] = u[i]
        if stop_reason != 0:
            elapsed = k - stop_tick
            scale = 1.0 - elapsed / ramp_ticks if ramp_ticks > 0 else 0.0
            if scale < 0.0:
                scale = 0.0
            for i in range(u.shape[0]):
                u[i] = u_stop[i] * scale
        for i in range(x.shape[0]):
            rec_x[k, i] = x[i]
        for i in range(y.shape[0]):
            rec_y[k, i] = y[i]
        for i in range(u.shape[0]):
            rec_u[k, i] = u[i]
        for i in range(aux.shape[0]):
            rec_aux[k, i] = aux[i]
        rec_status[k] = status
        if stop_reason != 0 and k - stop_tick >= ramp_ticks:
            return k + 1, stop_reason, stop_tick
        plant_step(t, dt, x, u, plant_params, plant_work, aux)
    return n_ticks, stop_reason, stop_tick
