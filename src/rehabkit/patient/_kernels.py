"""The simulated patient's torque, compiled: the hand-expanded twin of :func:`rehabkit.patient.model.patient_torque`.

A plant calls :func:`patient_torque_into` once per period (the model plant) or per multibody step (MuJoCo);
a test holds it against the readable form over random poses, rates and times.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["patient_torque_into", "follow_direction"]

FOLLOW_RATE = math.radians(2.0)  # rehabkit.patient.model.FOLLOW_RATE


@njit(cache=True, inline="always")
def follow_direction(params, axis):
    """``tanh(psi_ref'(s) / FOLLOW_RATE)`` on ``axis``: the programme's rate at the loop's phase, interpolated."""
    rows = params.programme_rates
    n = rows.shape[0]
    s = params.phase[0]
    k = min(max(int(s), 0), n - 1)
    k1 = min(k + 1, n - 1)
    frac = min(max(s - k, 0.0), 1.0)
    rate = (1.0 - frac) * rows[k, axis] + frac * rows[k1, axis]
    return math.tanh(rate / FOLLOW_RATE)


@njit(cache=True, inline="always")
def _passive(p, a, w):
    """The passive moment of one axis (parameters ``p``) at the angle ``a`` and rate ``w``."""
    walls = math.exp((a - p[3]) / p[5]) - math.exp((p[2] - a) / p[5])
    return -p[1] * (a - p[0]) - p[4] * walls - p[6] * w


@njit(cache=True, _nrt=False)
def patient_torque_into(t, psi0, psi1, psi2, w0, w1, w2, params, out):
    """The patient's generalised torques on ``(psi_x, psi_y, psi_z)`` (N m) into ``out`` (3,) at time ``t``.

    ``psi*`` are the angles (rad), ``w*`` their rates (rad/s); ``params`` is a
    :class:`~rehabkit.patient.model.PatientParams`. Zero when ``params.enabled`` is 0.
    """
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if params.enabled == 0.0:
        return
    for i in range(3):
        a = psi0 if i == 0 else (psi1 if i == 1 else psi2)
        w = w0 if i == 0 else (w1 if i == 1 else w2)
        out[i] = _passive(params.passive[i], a, w)
    eff = params.effort
    for r in range(eff.shape[0]):
        if not (eff[r, 4] <= t < eff[r, 5]):
            continue
        i = int(eff[r, 0])
        kind = int(eff[r, 1])
        if kind == 0:  # constant
            out[i] += eff[r, 2]
        elif kind == 1:  # sine
            out[i] += eff[r, 2] * math.sin(2.0 * math.pi * eff[r, 3] * (t - eff[r, 4]))
        elif kind == 2:  # follow the programme
            out[i] += eff[r, 2] * follow_direction(params, i)
        else:  # compensate a fraction of the passive moment: the patient moving on their own
            a = psi0 if i == 0 else (psi1 if i == 1 else psi2)
            w = w0 if i == 0 else (w1 if i == 1 else w2)
            out[i] -= eff[r, 6] * _passive(params.passive[i], a, w)
    sp = params.spastic
    for r in range(sp.shape[0]):
        i = int(sp[r, 0])
        d = sp[r, 1]
        a = psi0 if i == 0 else (psi1 if i == 1 else psi2)
        w = w0 if i == 0 else (w1 if i == 1 else w2)
        over = d * w - sp[r, 3]
        if d * (a - sp[r, 2]) > 0.0 and over > 0.0:
            out[i] -= d * sp[r, 4] * over
    tr = params.tremor
    for r in range(tr.shape[0]):
        out[int(tr[r, 0])] += tr[r, 1] * math.sin(2.0 * math.pi * tr[r, 2] * t)
