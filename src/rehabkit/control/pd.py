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
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError

__all__ = ["PDLaw", "TABLE_4_4", "pd_gravity_torque"]


class PDLaw(enum.IntEnum):
    """Which printed PD + gravity law: damping on the velocity error (2.79) or on the velocity (4.3).

    ``ERROR_DAMPING`` (0) is eq. (2.79) / (4.11) of the biped thesis, ``VELOCITY_DAMPING`` (1) eq. (4.3).

    Examples
    --------
    >>> PDLaw.parse("4.3"), PDLaw.parse("2.79") is PDLaw.ERROR_DAMPING
    (<PDLaw.VELOCITY_DAMPING: 1>, True)
    """

    ERROR_DAMPING = 0  # eq. (2.79) / (4.11)
    VELOCITY_DAMPING = 1  # eq. (4.3)

    @classmethod
    def parse(cls, value: PDLaw | str) -> PDLaw:
        """The law named by its equation (``"2.79"``, ``"4.11"``, ``"4.3"``), ``"error"``, ``"velocity"`` or itself.

        Parameters
        ----------
        value : PDLaw or str
            The law, or one of its names (case and surrounding spaces ignored).

        Returns
        -------
        PDLaw

        Raises
        ------
        InvalidParameterError
            ``value`` names no law.

        Examples
        --------
        >>> PDLaw.parse(" Velocity ")
        <PDLaw.VELOCITY_DAMPING: 1>
        >>> PDLaw.parse("2.80")
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: PD law must be one of ['2.79', '4.11', '4.3', 'error', 'velocity'],
        got '2.80'
        """
        if isinstance(value, PDLaw):
            return value
        names = {"2.79": cls.ERROR_DAMPING, "4.11": cls.ERROR_DAMPING, "error": cls.ERROR_DAMPING,
                 "4.3": cls.VELOCITY_DAMPING, "velocity": cls.VELOCITY_DAMPING}  # fmt: skip
        key = str(value).strip().lower()
        if key in names:
            return names[key]
        raise InvalidParameterError(f"PD law must be one of {sorted(names)}, got {value!r}")


#: Table 4.4 of the biped thesis, both legs (hip, knee, ankle): Kp in N m/rad, Kv in N m s/rad.
TABLE_4_4 = {
    "kp": np.array([90.0, 12.0, 1.3, 90.0, 12.0, 1.3]),
    "kv": np.array([12.0, 1.6, 0.9, 12.0, 1.6, 0.9]),
}


def pd_gravity_torque(
    q: ArrayLike,
    qd: ArrayLike,
    q_ref: ArrayLike,
    qd_ref: ArrayLike,
    kp: ArrayLike,
    kv: ArrayLike,
    law: PDLaw | int,
    gravity: ArrayLike,
) -> NDArray:
    """Joint torques of the PD + gravity law, eq. (2.79) or (4.3) of the biped thesis (readable form).

    Parameters
    ----------
    q, qd : array_like
        Joint angles (rad) and rates (rad/s).
    q_ref, qd_ref : array_like
        Their references.
    kp, kv : array_like
        Per-joint gains (N m/rad, N m s/rad), e.g. :data:`TABLE_4_4`.
    law : PDLaw
        ``ERROR_DAMPING`` (2.79) damps ``q_d' - q'``, ``VELOCITY_DAMPING`` (4.3) damps ``-q'``.
    gravity : array_like
        ``g(q)``, the model's gravity vector at ``q`` (N m).

    Returns
    -------
    ndarray
        ``tau`` (N m). The loop runs the compiled twin :func:`rehabkit.control._kernels.pd_gravity_torque_into`.

    Examples
    --------
    >>> pd_gravity_torque([0.1], [0.0], [0.2], [1.0], [90.0], [12.0], PDLaw.ERROR_DAMPING, [0.5]).round(6).tolist()
    [21.5]
    >>> pd_gravity_torque([0.1], [0.0], [0.2], [1.0], [90.0], [12.0], PDLaw.VELOCITY_DAMPING, [0.5]).round(6).tolist()
    [9.5]
    """
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    damping = (np.asarray(qd_ref, dtype=float) - qd) if PDLaw(law) is PDLaw.ERROR_DAMPING else -qd
    return np.asarray(kp) * (np.asarray(q_ref, dtype=float) - q) + np.asarray(kv) * damping + np.asarray(gravity)
