"""The compiled fixed-rate loop: :func:`advance` runs ticks of any four components (see :mod:`rehabkit.sim.loop`).

:func:`advance` takes the components as compiled functions, so it is specialised for each set of
them. It is never called from Python: each mechanism defines, at module level, one small cached
kernel per component set that calls it (``advance_mode_1`` in
:mod:`rehabkit.mechanisms.ankle._loop_kernels`, for instance). numba caches such a kernel with
everything it calls compiled in, so a new process loads the loop from the cache instead of
specialising it again; a kernel that took the components as arguments could not be cached (numba
keys it by the dispatcher objects, which differ from process to process).

Compiled without numba's runtime (``_nrt=False``): passing arrays and named tuples of arrays costs
no reference counting, and a component that would allocate fails to compile instead of running
slowly. The loop releases the GIL (the kernels are ``nogil``), so runs in different threads proceed
in parallel.
"""

from __future__ import annotations

from numba import njit

from rehabkit.sim.loop import Counter
from rehabkit.sim.safety import StopReason

__all__ = ["advance"]


@njit(_nrt=False, inline="always")
def _record_tick(data, k, status):
    for i in range(data.x.shape[0]):
        data.rec_x[k, i] = data.x[i]
    for i in range(data.y.shape[0]):
        data.rec_y[k, i] = data.y[i]
    for i in range(data.u.shape[0]):
        data.rec_u[k, i] = data.u[i]
    for i in range(data.aux.shape[0]):
        data.rec_aux[k, i] = data.aux[i]
    data.rec_status[k] = status


@njit(_nrt=False, inline="always")
def advance(plant_step, sensor_read, controller_update, supervisor_check, model, data, ticks):
    """Run up to ``ticks`` ticks of the loop ``(model, data)``; returns how many ran.

    Each tick k, at ``t = k dt``: the sensor reads ``x`` into ``y`` (a status, 0 when valid); unless
    the run is stopping, the controller computes ``u`` from ``y`` and ``references[k]`` and the
    supervisor checks the tick (a :class:`~rehabkit.sim.safety.StopReason`); after a stop the command
    ramps linearly from its value at the stop to zero over ``ramp_ticks`` ticks, the controller
    bypassed; the tick is recorded; then the plant advances ``x`` over ``[t, t + dt]`` with ``u``
    held (zero-order hold) and writes ``aux``. The run ends after its last tick or once the ramp is
    complete. All state stays in ``data``: calling this with k ticks N/k times gives the same bits
    as calling it once with N.
    """
    counters = data.counters
    n_ticks = model.references.shape[0]
    done = 0
    while done < ticks and counters[Counter.FINISHED] == 0:
        k = counters[Counter.TICK]
        if k >= n_ticks:
            counters[Counter.FINISHED] = 1
            break
        t = k * model.dt
        ref = model.references[k]
        status = sensor_read(t, data.x, model.sensor, data.sensor, data.y)
        if counters[Counter.STOP_REASON] == 0:
            controller_update(t, data.y, ref, model.controller, data.controller, data.u)
            reason = supervisor_check(t, data.y, status, data.u, ref, data.aux, model.supervisor, data.supervisor)
            if reason != StopReason.NONE:
                counters[Counter.STOP_REASON] = reason
                counters[Counter.STOP_TICK] = k
                for i in range(data.u.shape[0]):
                    data.u_stop[i] = data.u[i]
        if counters[Counter.STOP_REASON] != 0:
            elapsed = k - counters[Counter.STOP_TICK]
            scale = 1.0 - elapsed / model.ramp_ticks if model.ramp_ticks > 0 else 0.0
            if scale < 0.0:
                scale = 0.0
            for i in range(data.u.shape[0]):
                data.u[i] = data.u_stop[i] * scale
        _record_tick(data, k, status)
        done += 1
        counters[Counter.TICK] = k + 1
        if counters[Counter.STOP_REASON] != 0 and k - counters[Counter.STOP_TICK] >= model.ramp_ticks:
            counters[Counter.FINISHED] = 1
            break
        plant_step(t, model.dt, data.x, data.u, model.plant, data.plant, data.aux)
        if k + 1 >= n_ticks:
            counters[Counter.FINISHED] = 1
    return done
