"""Gait reference of the biped thesis: quintic blends through via points at % of the gait cycle (§4.3.5).

The thesis picks hip, knee and ankle angles of human sagittal-plane gait
(Figs. 4.6-4.8 after Nordin & Frankel) every 10 % of the cycle (Table 4.5),
keeps a few of them as via points (Table 4.6) and joins consecutive via points
by the quintic (4.4)-(4.10) with zero velocity and acceleration at every via
point ("las velocidades y aceleraciones son definidas nulas"), the final
conditions of one pair being the initial conditions of the next. A gait cycle
lasts 12 s (10 % = 1.2 s, "step 1.2 seg."); Table 4.7 lists the result every
10 %, truncated (not rounded) to 0.1 deg.

Table 4.6 only survives as a tab layout in the source; its columns are
hip {0: 25, 50: -15, 80: 32, 100: 25}, knee {0: 10, 10: 21, 40: 8, 70: 65,
100: 10}, ankle {0: -5, 20: 7, 40: 15, 60: -16, 80: 8, 100: -5} (deg), the
reading that reproduces every entry of Table 4.7 (deviation G4).

Conventions (deviations G5 and G6 of ``docs/deviations.md``):

* Via-point angles are *anatomical*: hip flexion, knee flexion, ankle
  dorsiflexion positive (as in Tables 4.5-4.7).
* Robot joint angles ``q = [theta1 .. theta6]`` (right hip, knee, ankle, left
  hip, knee, ankle) follow the DH frames of the thesis's §3.2: positive swings the
  distal link forward, so anatomical knee flexion is a *negative* theta2 /
  theta5. The robot angle is ``sign * anatomical`` with signs (+1, -1, +1)
  (deviation G5; Table 5.2 allows the knee only in [-90, 0] deg).
* The right leg (SPD) starts at 0 % (heel contact), the left leg (SPI) at 50 %
  ("oscilación inicial"): ``q_left(t) = q_right(t + 6 s)``, which for a 12-s
  period is also ``q_right(t - 6 s)``, half a cycle behind (deviation G6; the
  thesis does not say which leg starts).

Angles are radians, times seconds; percentages of the cycle are in [0, 100].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.trajectories.polynomial import PointToPoint

__all__ = [
    "JOINTS",
    "GAIT_CYCLE_S",
    "LEFT_LEG_PHASE",
    "ROBOT_SIGN",
    "TABLE_4_5_DEG",
    "TABLE_4_6_DEG",
    "JointViaPoints",
    "GaitPattern",
    "THESIS_GAIT",
    "anatomical_angles_at_percent",
    "gait_angles_at_percent",
    "gait_reference",
]

JOINTS = ("hip", "knee", "ankle")
"""The joints of one leg, in the order of q (each leg's three angles: hip, knee, ankle)."""

GAIT_CYCLE_S = 12.0
"""Duration of one gait cycle (s): "% de ciclo de marcha (12 segundos)", Table 4.6; 10 % = 1.2 s, Table 4.7."""

LEFT_LEG_PHASE = 0.5
"""Fraction of the cycle by which the left leg's pattern is shifted (§4.3.5: the other leg starts at 50 %)."""

ROBOT_SIGN = (1, -1, 1)
"""Anatomical -> robot sign of (hip, knee, ankle): knee flexion is a negative robot angle (deviation G5)."""

TABLE_4_5_DEG = {
    "hip": (25.0, 20.0, 8.0, -2.0, -10.0, -15.0, 0.0, 20.0, 32.0, 23.0, 25.0),
    "knee": (10.0, 21.0, 14.0, 7.0, 8.0, 19.0, 50.0, 65.0, 40.0, 0.0, 10.0),
    "ankle": (-5.0, 4.0, 7.0, 9.0, 15.0, 5.0, -16.0, 0.0, 8.0, 1.0, -5.0),
}
"""Table 4.5 of the biped thesis, proposed angles (deg) at 0, 10, ..., 100 % of the cycle."""

TABLE_4_6_DEG = {
    "hip": ((0.0, 25.0), (50.0, -15.0), (80.0, 32.0), (100.0, 25.0)),
    "knee": ((0.0, 10.0), (10.0, 21.0), (40.0, 8.0), (70.0, 65.0), (100.0, 10.0)),
    "ankle": ((0.0, -5.0), (20.0, 7.0), (40.0, 15.0), (60.0, -16.0), (80.0, 8.0), (100.0, -5.0)),
}
"""Table 4.6 of the biped thesis, the via points used: (% of cycle, anatomical angle in deg).

The columns are recovered from the tab layout (deviation G4).
"""

# A pattern must close on itself for the gait to repeat; via-point angles are
# typed in degrees and converted, so 1e-12 rad only absorbs that rounding.
_PERIODIC_TOL = 1e-12


def _check_percent(p: ArrayLike, name: str = "gait-cycle percentage") -> NDArray:
    a = np.asarray(p, dtype=float)
    if not np.all(np.isfinite(a)):
        raise InvalidParameterError(f"{name} must be finite, got {p!r}")
    if a.size and (a.min() < 0.0 or a.max() > 100.0):
        bad = float(a.min()) if a.min() < 0.0 else float(a.max())
        raise InvalidParameterError(f"{name} must lie in [0, 100] %, got {bad:.15g} %")
    return a


@dataclass(frozen=True)
class JointViaPoints:
    """Via points of one joint over one gait cycle: anatomical angles (rad) at percentages of the cycle.

    The percentages start at 0, end at 100 and increase strictly; the angle at
    100 % equals the one at 0 %, so that the pattern repeats (§4.3.5: "the
    100 % column is the 0 % column").

    Parameters
    ----------
    joint : str
        The joint's name, for messages.
    percent : tuple of float
        Percentages of the cycle, from 0 to 100, increasing.
    angle : tuple of float
        The anatomical angle (rad) at each percentage.

    Raises
    ------
    InvalidParameterError
        Fewer than two points, not one angle per percentage, a value that is not finite,
        percentages that do not run from 0 to 100 increasing, or an angle at 100 % that differs
        from the one at 0 %.

    Examples
    --------
    >>> hip = JointViaPoints.from_degrees("hip", TABLE_4_6_DEG["hip"])
    >>> hip.percent, np.degrees(hip.angle).round(6).tolist()
    ((0.0, 50.0, 80.0, 100.0), [25.0, -15.0, 32.0, 25.0])
    >>> JointViaPoints.from_degrees("hip", [(0, 25), (100, 20)])
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: hip via-point angle at 100 % (20 deg) must equal the angle at 0 %
    (25 deg) for the cycle to repeat
    """

    joint: str
    percent: tuple[float, ...]
    angle: tuple[float, ...]

    def __post_init__(self) -> None:
        name = str(self.joint)
        p = np.asarray(self.percent, dtype=float)
        q = np.asarray(self.angle, dtype=float)
        if p.ndim != 1 or p.shape != q.shape or p.size < 2:
            raise InvalidParameterError(
                f"{name} via points: give at least two percentages and one angle per percentage, "
                f"got {p.size} percentages and {q.size} angles"
            )
        if not np.all(np.isfinite(p)):
            raise InvalidParameterError(f"{name} via-point percentages must be finite, got {self.percent!r}")
        if not np.all(np.isfinite(q)):
            raise InvalidParameterError(f"{name} via-point angles must be finite, got {self.angle!r}")
        outside = (p < 0.0) | (p > 100.0)
        if np.any(outside):
            bad = float(p[np.argmax(outside)])
            raise InvalidParameterError(f"{name} via-point percentage {bad:g} % is outside [0, 100] %")
        steps = np.diff(p)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0))
            raise InvalidParameterError(
                f"{name} via-point percentages must increase strictly: {p[i + 1]:g} % follows {p[i]:g} %"
            )
        if p[0] != 0.0 or p[-1] != 100.0:
            raise InvalidParameterError(
                f"{name} via-point percentages must run from 0 % to 100 % of the cycle, got {p[0]:g} % to {p[-1]:g} %"
            )
        if abs(q[-1] - q[0]) > _PERIODIC_TOL:
            raise InvalidParameterError(
                f"{name} via-point angle at 100 % ({math.degrees(q[-1]):g} deg) must equal the angle at 0 % "
                f"({math.degrees(q[0]):g} deg) for the cycle to repeat"
            )
        object.__setattr__(self, "joint", name)
        object.__setattr__(self, "percent", tuple(float(x) for x in p))
        object.__setattr__(self, "angle", tuple(float(x) for x in q))

    @classmethod
    def from_degrees(cls, joint: str, points: ArrayLike) -> JointViaPoints:
        """From ``[(percent, angle_deg), ...]`` as in Table 4.6.

        Parameters
        ----------
        joint : str
            The joint's name.
        points : array_like, shape (n, 2)
            ``(percent, angle in degrees)`` pairs.

        Returns
        -------
        JointViaPoints

        Raises
        ------
        InvalidParameterError
            ``points`` are not pairs, or the via points are not valid (see the class).
        """
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InvalidParameterError(f"{joint} via points must be (percent, angle_deg) pairs, got {points!r}")
        return cls(joint, tuple(pts[:, 0]), tuple(np.radians(pts[:, 1])))

    def blend(self) -> PointToPoint:
        """The quintic blends (4.4)-(4.10) of the biped thesis with zero via-point rates, over % of the cycle.

        Returns
        -------
        PointToPoint
            Set-points at the via-point percentages (the time axis is % of the cycle).

        Examples
        --------
        >>> blend = JointViaPoints.from_degrees("knee", TABLE_4_6_DEG["knee"]).blend()
        >>> blend.kind, round(float(np.degrees(blend.evaluate(20.0)[0])), 3)  # Table 4.7: 18.2
        ('quintic', 18.272)
        """
        return PointToPoint(np.asarray(self.angle), np.asarray(self.percent), "quintic")


@dataclass(frozen=True, eq=False)
class GaitPattern:
    """Reference angles of both legs over the gait cycle (biped thesis §4.3.5, Tables 4.5-4.7).

    Parameters
    ----------
    hip, knee, ankle : JointViaPoints
        Anatomical via points of one leg.
    cycle_s : float
        Duration of one gait cycle (s), 12 s in the thesis.
    left_phase : float
        Fraction of the cycle the left leg is shifted by: ``q_left(t) = q_right(t + left_phase * cycle_s)``.
    robot_sign : tuple of int
        Anatomical -> robot sign of hip, knee, ankle (+1 or -1 each).

    Raises
    ------
    InvalidParameterError
        A joint's via points are not :class:`JointViaPoints`, the cycle is not a time > 0, the
        phase is not in [0, 1), or a sign is not +1 or -1.

    Examples
    --------
    >>> gait = GaitPattern.thesis()
    >>> q, qd, qdd = gait.anatomical_at_percent(30.0)  # Table 4.7 at 30 %: -2.3, 10.7, 11
    >>> np.degrees(q).round(3).tolist()
    [-2.302, 10.728, 11.0]
    >>> np.degrees(gait.angles_at_percent(0.0)).round(3).tolist()  # right leg at 0 %, left at 50 %
    [25.0, -10.0, -5.0, -15.0, -19.963, -0.5]
    """

    hip: JointViaPoints
    knee: JointViaPoints
    ankle: JointViaPoints
    cycle_s: float = GAIT_CYCLE_S
    left_phase: float = LEFT_LEG_PHASE
    robot_sign: tuple[int, int, int] = ROBOT_SIGN
    _blends: tuple[PointToPoint, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for j in JOINTS:
            if not isinstance(getattr(self, j), JointViaPoints):
                raise InvalidParameterError(f"{j} via points must be JointViaPoints, got {getattr(self, j)!r}")
        c = float(self.cycle_s)
        if not (math.isfinite(c) and c > 0.0):
            raise InvalidParameterError(f"gait cycle duration must be a finite time > 0 s, got {self.cycle_s!r}")
        ph = float(self.left_phase)
        if not (math.isfinite(ph) and 0.0 <= ph < 1.0):
            raise InvalidParameterError(f"left-leg phase must be a fraction of the cycle in [0, 1), got {ph!r}")
        sign = tuple(self.robot_sign)
        if len(sign) != 3 or any(s not in (1, -1) for s in sign):
            raise InvalidParameterError(f"robot sign of (hip, knee, ankle) must be three of +1/-1, got {sign!r}")
        object.__setattr__(self, "cycle_s", c)
        object.__setattr__(self, "left_phase", ph)
        object.__setattr__(self, "robot_sign", tuple(int(s) for s in sign))
        object.__setattr__(self, "_blends", tuple(getattr(self, j).blend() for j in JOINTS))

    @classmethod
    def from_degrees(cls, hip: ArrayLike, knee: ArrayLike, ankle: ArrayLike, **kwargs: Any) -> GaitPattern:
        """From ``[(percent, angle_deg), ...]`` lists per joint (Table 4.6 form).

        Parameters
        ----------
        hip, knee, ankle : array_like, shape (n, 2)
            Each joint's ``(percent, angle in degrees)`` pairs.
        **kwargs
            ``cycle_s``, ``left_phase``, ``robot_sign``.

        Returns
        -------
        GaitPattern

        Raises
        ------
        InvalidParameterError
            Invalid via points or settings (see the class).

        Examples
        --------
        The thesis's gait played in a 6-s cycle:

        >>> fast = GaitPattern.from_degrees(TABLE_4_6_DEG["hip"], TABLE_4_6_DEG["knee"], TABLE_4_6_DEG["ankle"],
        ...                                 cycle_s=6.0)
        >>> np.degrees(fast.reference(3.0)[0]).round(3).tolist()
        [-15.0, -19.963, -0.5, 25.0, -10.0, -5.0]
        """
        return cls(
            JointViaPoints.from_degrees("hip", hip),
            JointViaPoints.from_degrees("knee", knee),
            JointViaPoints.from_degrees("ankle", ankle),
            **kwargs,
        )

    @classmethod
    def thesis(cls) -> GaitPattern:
        """The via points of Table 4.6, 12-s cycle, left leg at 50 %, knee sign -1.

        Returns
        -------
        GaitPattern
            The same pattern as :data:`THESIS_GAIT`.
        """
        return cls.from_degrees(TABLE_4_6_DEG["hip"], TABLE_4_6_DEG["knee"], TABLE_4_6_DEG["ankle"])

    def anatomical_at_percent(self, percent: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Anatomical hip, knee, ankle angles of one leg at ``percent`` of its own cycle, with rates.

        Each joint follows the quintic blends (4.4)-(4.10) of the biped thesis with zero velocity
        and acceleration at the via points; the blend is evaluated in percent
        units, so values at integer percentages are exact to rounding (the
        Table 4.7 entries).

        Parameters
        ----------
        percent : array_like
            Percentages of the cycle, in [0, 100].

        Returns
        -------
        q, dq_dt, d2q_dt2 : ndarray, shape ``percent.shape + (3,)``
            Angles (rad) and their time derivatives (rad/s, rad/s^2).

        Raises
        ------
        InvalidParameterError
            A percentage is not finite or outside [0, 100].
        """
        p = _check_percent(percent)
        rate = 100.0 / self.cycle_s  # d(percent)/dt
        out = [np.empty(p.shape + (3,)) for _ in range(3)]
        for j, blend in enumerate(self._blends):
            q, dq, ddq = blend.evaluate(p)
            out[0][..., j] = q
            out[1][..., j] = dq * rate
            out[2][..., j] = ddq * rate**2
        return out[0], out[1], out[2]

    def _both_legs(self, p_right: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        p_left = np.mod(p_right + 100.0 * self.left_phase, 100.0)
        sign = np.asarray(self.robot_sign, dtype=float)
        right = self.anatomical_at_percent(p_right)
        left = self.anatomical_at_percent(p_left)
        q, qd, qdd = (np.concatenate([sign * r, sign * lf], axis=-1) for r, lf in zip(right, left))
        return q, qd, qdd

    def angles_at_percent(self, percent: ArrayLike) -> NDArray:
        """Robot joint angles ``[theta1 .. theta6]`` (rad) when the right leg is at ``percent`` of its cycle.

        The left leg is at ``(percent + 100 * left_phase) mod 100``; the anatomical -> robot
        signs are applied (knee flexion negative, deviation G5).

        Parameters
        ----------
        percent : array_like
            Percentages of the cycle, in [0, 100].

        Returns
        -------
        ndarray, shape ``percent.shape + (6,)``

        Raises
        ------
        InvalidParameterError
            A percentage is not finite or outside [0, 100].
        """
        return self._both_legs(_check_percent(percent))[0]

    def reference(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Desired ``q_d, qd_d, qdd_d`` of all six joints at times ``t`` (s), periodic with ``cycle_s``.

        ``t = 0`` is heel contact of the right leg (0 % of its cycle).

        Parameters
        ----------
        t : array_like
            Times (s), any real values.

        Returns
        -------
        q, qd, qdd : ndarray, shape ``t.shape + (6,)``
            rad, rad/s, rad/s^2.

        Raises
        ------
        InvalidParameterError
            A time is not finite.
        """
        tt = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(tt)):
            raise InvalidParameterError(f"time t must be finite, got {t!r}")
        p = np.clip(np.mod(tt, self.cycle_s) * (100.0 / self.cycle_s), 0.0, 100.0)
        return self._both_legs(p)


THESIS_GAIT = GaitPattern.thesis()
"""The gait of the biped thesis (Table 4.6 via points, 12-s cycle, left leg at 50 %, knee sign -1)."""


def anatomical_angles_at_percent(percent: ArrayLike, pattern: GaitPattern | None = None) -> NDArray:
    """Anatomical hip, knee, ankle angles (rad) of one leg at ``percent`` of its cycle: Table 4.7 in radians.

    Parameters
    ----------
    percent : array_like
        Percentages of the cycle, in [0, 100].
    pattern : GaitPattern, optional
        :data:`THESIS_GAIT` by default.

    Returns
    -------
    ndarray, shape ``percent.shape + (3,)``

    Raises
    ------
    InvalidParameterError
        A percentage is not finite or outside [0, 100].

    Examples
    --------
    Table 4.7 at 0, 10 and 20 % (it truncates to 0.1 deg: 22.6, 12.3, 18.2):

    >>> np.degrees(anatomical_angles_at_percent([0, 10, 20])).round(3).tolist()
    [[25.0, 10.0, -5.0], [22.683, 21.0, 1.0], [12.302, 18.272, 7.0]]
    """
    return (pattern or THESIS_GAIT).anatomical_at_percent(percent)[0]


def gait_angles_at_percent(percent: ArrayLike, pattern: GaitPattern | None = None) -> NDArray:
    """The six robot joint angles (rad) with the right leg at ``percent`` of its gait cycle.

    ``[right hip, right knee, right ankle, left hip, left knee, left ankle]``,
    robot sign convention (knee flexion negative), left leg half a cycle
    apart; quintic blends (4.4)-(4.10) of the biped thesis through the via points of Table 4.6.
    ``percent`` must lie in [0, 100]. ``np.degrees`` of the result carries
    rad/deg rounding of order 1e-14 deg (-14.999999999999998 for -15); round
    for display.

    Parameters
    ----------
    percent : array_like
        The right leg's percentage of its cycle, in [0, 100].
    pattern : GaitPattern, optional
        :data:`THESIS_GAIT` by default.

    Returns
    -------
    ndarray, shape ``percent.shape + (6,)``

    Raises
    ------
    InvalidParameterError
        A percentage is not finite or outside [0, 100].

    Examples
    --------
    At 70 % the right knee is at its 65 deg of flexion, a robot angle of -65 deg:

    >>> np.degrees(gait_angles_at_percent(70)).round(3).tolist()
    [22.136, -65.0, -4.0, 12.302, -18.272, 7.0]
    """
    return (pattern or THESIS_GAIT).angles_at_percent(percent)


def gait_reference(t: ArrayLike, pattern: GaitPattern | None = None) -> tuple[NDArray, NDArray, NDArray]:
    """Desired joint angles, rates and accelerations ``(q, qd, qdd)`` of the six joints at times ``t`` (s).

    The gait reference of §4.3.5 of the biped thesis (quintic blends (4.4)-(4.10) through Table
    4.6, 12-s cycle), periodic in ``t``, with the right leg at 0 % at ``t = 0``
    and the left leg half a cycle apart, robot sign convention.

    Parameters
    ----------
    t : array_like
        Times (s).
    pattern : GaitPattern, optional
        :data:`THESIS_GAIT` by default.

    Returns
    -------
    q, qd, qdd : ndarray, shape ``t.shape + (6,)``
        rad, rad/s, rad/s^2.

    Raises
    ------
    InvalidParameterError
        A time is not finite.

    Examples
    --------
    >>> q, qd, qdd = gait_reference([0.0, 8.4])  # 0 % and 70 % of the right leg's cycle
    >>> q.shape, np.degrees(q[1]).round(3).tolist()
    ((2, 6), [22.136, -65.0, -4.0, 12.302, -18.272, 7.0])
    """
    return (pattern or THESIS_GAIT).reference(t)
