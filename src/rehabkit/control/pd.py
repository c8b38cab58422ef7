"""PD control with gravity compensation (Takegaki & Arimoto 1981), biped thesis §2.5 and §4.3.4.

With ``q~ = q_d - q`` the thesis prints two laws:

* eq. (2.79)/(4.11), damping on the velocity error:  ``tau = Kp q~ + Kv (q_d' - q') + g(q)``;
* eq. (4.3), damping on the velocity:                ``tau = Kp q~ - Kv q' + g(q)``.

They coincide for constant set-points (where the closed loop is globally
asymptotically stable, §2.5.1); on a moving reference (4.3) lags by about
``(Kv/Kp) q_d'``. Gains are diagonal (one Kp, Kv per joint), SI with angles in
radians: Table 4.4 of the thesis is :data:`TABLE_4_4`.
"""

from __future__ import annotations

import enum

import numpy as np
from numba import njit

__all__ = ["PDLaw", "TABLE_4_4", "pd_gravity_torque_into"]


class PDLaw(enum.IntEnum):
    """Which printed PD + gravity law: damping on the velocity error (2.79) or on the velocity (4.3)."""

    ERROR_DAMPING = 0  # eq. (2.79) / (4.11)
    VELOCITY_DAMPING = 1  # eq. (4.3)

    @classmethod
    def parse(cls, value) -> PDLaw:
        if isinstance(value, PDLaw):
            return value
        names = {"2.79": cls.ERROR_DAMPING, "4.11": cls.ERROR_DAMPING, "error": cls.ERROR_DAMPING,
                 "4.3": cls.VELOCITY_DAMPING, "velocity": cls.VELOCITY_DAMPING}  # fmt: skip
        key = str(value).strip().lower()
        if key in names:
            return names[key]
        from rehabkit.errors import InvalidParameterError

        raise InvalidParameterError(f"PD law must be one of {sorted(names)}, got {value!r}")


#: Table 4.4 of the biped thesis, both legs (hip, knee, ankle): Kp in N m/rad, Kv in N m s/rad.
TABLE_4_4 = {
    "kp": np.array([90.0, 12.0, 1.3, 90.0, 12.0, 1.3]),
    "kv": np.array([12.0, 1.6, 0.9, 12.0, 1.6, 0.9]),
}


@njit(cache=True, inline="always")
def pd_gravity_torque_into(q, qd, q_ref, qd_ref, kp, kv, law, gravity, tau):
    """``tau[i] = Kp_i (q_d - q)_i + Kv_i (qd_d_i - qd_i or -qd_i) + g_i(q)`` (2.79) or (4.3).

    ``gravity`` is g(q) evaluated by the caller (the model's gravity vector); ``law`` a :class:`PDLaw` value.
    """
    for i in range(q.shape[0]):
        damping = (qd_ref[i] - qd[i]) if law == 0 else -qd[i]
        tau[i] = kp[i] * (q_ref[i] - q[i]) + kv[i] * damping + gravity[i]
