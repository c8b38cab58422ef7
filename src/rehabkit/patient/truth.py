"""What an assessment of a simulated patient should find: its true range of motion, stiffness and spasticity.

The definitions are the assessment's (:mod:`rehabkit.mechanisms.ankle.assessment`), applied to the model
instead of to measurements:

* the **passive range of motion** of a direction is the angle at which the elastic passive moment resisting
  that direction reaches the assessment's torque threshold (a slow ramp's end);
* the **stiffness** of a direction is the least-squares slope of that resisting moment against the angle, from
  the ramp's start to the range's end (N m/rad);
* the **spasticity threshold** is the reflex's speed threshold, and its catch angle the reflex's.

Examples
--------
>>> from rehabkit.patient import load_patient
>>> p = load_patient("normal")
>>> round(math.degrees(true_range_of_motion(p.joints[0], +1, 8.0)), 2)
32.88
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from rehabkit.errors import InvalidParameterError
from rehabkit.patient.model import PassiveJoint, passive_elastic_torque

__all__ = ["true_range_of_motion", "true_stiffness", "resisting_torque"]


def resisting_torque(joint: PassiveJoint, direction: int, angle: float | np.ndarray) -> np.ndarray:
    """The elastic passive moment (N m) resisting a motion in ``direction`` (+1 or -1) at ``angle`` (rad).

    Examples
    --------
    >>> from rehabkit.patient import PassiveJoint
    >>> float(resisting_torque(PassiveJoint(stiffness=10.0, wall_torque=0.0), -1, -0.1))
    1.0
    """
    return -float(direction) * passive_elastic_torque(joint, angle)


def true_range_of_motion(joint: PassiveJoint, direction: int, threshold: float, start: float = 0.0) -> float:
    """The angle (rad) past ``start`` in ``direction`` at which the resisting passive moment reaches ``threshold``.

    Parameters
    ----------
    joint : PassiveJoint
    direction : int
        +1 or -1.
    threshold : float
        N m.
    start : float
        Where the ramp begins (rad).

    Returns
    -------
    float

    Raises
    ------
    InvalidParameterError
        ``direction`` is not +-1, or the moment already exceeds ``threshold`` at ``start``.

    Examples
    --------
    >>> from rehabkit.patient import load_patient
    >>> round(math.degrees(true_range_of_motion(load_patient("stiff").joints[0], -1, 8.0)), 2)
    -4.92
    """
    if direction not in (1, -1):
        raise InvalidParameterError(f"direction must be +1 or -1, got {direction!r}")

    def f(a):
        return float(resisting_torque(joint, direction, a)) - threshold

    if f(start) >= 0.0:
        raise InvalidParameterError(
            f"passive moment at the ramp's start = {f(start) + threshold:.3g} N m already reaches the threshold "
            f"(limit < {threshold:g} N m)"
        )
    far = start + direction * math.pi / 2
    return float(brentq(f, start, far, xtol=1e-12))


def true_stiffness(joint: PassiveJoint, direction: int, start: float, end: float, samples: int = 201) -> float:
    """The least-squares slope (N m/rad) of the resisting passive moment against the angle moved, ``start`` to ``end``.

    Examples
    --------
    >>> from rehabkit.patient import PassiveJoint
    >>> round(true_stiffness(PassiveJoint(stiffness=12.0, wall_torque=0.0), 1, 0.0, 0.3), 6)
    12.0
    """
    angles = np.linspace(start, end, samples)
    moved = direction * (angles - start)
    return float(np.polyfit(moved, resisting_torque(joint, direction, angles), 1)[0])
