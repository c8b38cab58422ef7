"""Forward kinematics of the biped by Denavit–Hartenberg (biped thesis §3.2, eqs. 2.1–2.2, 3.1–3.33, 5.1–5.2).

Each leg is the chain ``^0A_1 · ^1A_2(theta_1) · ^2A_3(theta_2) · ^3A_3f(theta_3)``
(right leg; the left leg is the same with theta_4..6 and the hip at x0 = -L).
``^0A_1 = Trans(+-L, 0, 0) · Rot(y0, 90°)`` places the hip joint's frame, and
every DH row is ``(theta_i, d_i = 0, a_i = l_i, alpha_i = 0)`` (Tables 3.1,
3.2). The thesis names the matrix of DH row i ``^iA_{i+1}`` (its frame "1" is
the hip joint frame); here the four frames of a leg are, in order,
``hip`` (^0A_1), ``knee`` (^0A_2), ``ankle`` (^0A_3) and ``foot end`` (^0A_3f).

Every function takes joint angles ``q`` of shape (..., 6), ordered
``[right hip, knee, ankle, left hip, knee, ankle]`` (rad), and returns arrays
with the same leading dimensions followed by a leg axis (0 right, 1 left).
Coordinates are in the base frame {0} (x0 lateral towards the right leg,
y0 forward, z0 up), in metres.

Examples
--------
>>> import numpy as np
>>> from rehabkit.mechanisms.biped import joint_positions, load_biped
>>> q = np.radians([30, -60, 20, 0, 0, 0])  # right hip flexed 30 deg, knee flexed 60 deg
>>> joint_positions(load_biped(), q)[0].round(4) + 0.0  # right hip, knee, ankle, foot end
array([[ 0.1   ,  0.    ,  0.    ],
       [ 0.1   ,  0.1284, -0.2224],
       [ 0.1   ,  0.0144, -0.4198],
       [ 0.1   ,  0.0005, -0.4986]])
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.biped.model import BipedModel, as_joint_array

__all__ = [
    "FRAME_NAMES",
    "HIP_ROTATION",
    "dh_transform",
    "hip_transform",
    "leg_frames",
    "joint_positions",
    "com_positions",
    "link_angles",
    "sagittal_points",
]

#: The four frames of a leg, in the order of :func:`leg_frames` and :func:`joint_positions`.
FRAME_NAMES = ("hip", "knee", "ankle", "foot end")

#: Rot(y0, +90°), the rotation part of ^0A_1 and ^0A_4 (eqs. 3.7, 3.17): x1
#: points down along the thigh at theta = 0, z1 = x0 is the joint axis.
HIP_ROTATION = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

_SIDES = {"right": 1.0, "left": -1.0}


def dh_transform(theta: ArrayLike, d: ArrayLike = 0.0, a: ArrayLike = 0.0, alpha: ArrayLike = 0.0) -> NDArray:
    """The standard DH link matrix, eqs. (2.1)–(2.2) of the biped thesis.

    ``^{i-1}A_i = Rot(z, theta) Trans(0, 0, d) Trans(a, 0, 0) Rot(x, alpha)``
    (the thesis's elementary translation "a_i(0, 0, a_i)" is (a_i, 0, 0);
    docs/deviations.md, B6).

    Parameters
    ----------
    theta : array_like
        Joint angle ``theta_i`` (rad).
    d : array_like, optional
        Offset ``d_i`` along the previous z axis (m).
    a : array_like, optional
        Link length ``a_i`` along the new x axis (m).
    alpha : array_like, optional
        Twist ``alpha_i`` about the new x axis (rad).

    Returns
    -------
    ndarray, shape ``broadcast + (4, 4)``
        The homogeneous transforms; the arguments broadcast against each other.

    Examples
    --------
    >>> import numpy as np
    >>> dh_transform(np.pi / 2, a=0.3).round(3) + 0.0  # a leg row of Tables 3.1-3.2: (3.1)
    array([[ 0. , -1. ,  0. ,  0. ],
           [ 1. ,  0. ,  0. ,  0.3],
           [ 0. ,  0. ,  1. ,  0. ],
           [ 0. ,  0. ,  0. ,  1. ]])
    >>> dh_transform([0.0, 0.1, 0.2], a=0.25).shape
    (3, 4, 4)
    """
    th, dd, aa, al = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (theta, d, a, alpha)))
    ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(al), np.sin(al)
    out = np.zeros(th.shape + (4, 4))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2], out[..., 0, 3] = ct, -ca * st, sa * st, aa * ct
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2], out[..., 1, 3] = st, ca * ct, -sa * ct, aa * st
    out[..., 2, 1], out[..., 2, 2], out[..., 2, 3] = sa, ca, dd
    out[..., 3, 3] = 1.0
    return out


def hip_transform(model: BipedModel, side: str) -> NDArray:
    """``^0A_1`` (right, eq. 3.7) or ``^0A_4`` (left, eq. 3.17): ``Trans(+-L, 0, 0) Rot(y0, 90°)``, (4, 4).

    Parameters
    ----------
    model : BipedModel
        Gives the hip half-width ``L``.
    side : {"right", "left"}
        The leg.

    Returns
    -------
    ndarray, shape (4, 4)
        The hip joint's frame in the base frame {0}.

    Raises
    ------
    InvalidParameterError
        ``side`` is neither ``"right"`` nor ``"left"``.

    Examples
    --------
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> hip_transform(load_biped(), "left")
    array([[ 0. ,  0. ,  1. , -0.1],
           [ 0. ,  1. ,  0. ,  0. ],
           [-1. ,  0. ,  0. ,  0. ],
           [ 0. ,  0. ,  0. ,  1. ]])
    """
    try:
        sign = _SIDES[side]
    except (KeyError, TypeError):
        raise InvalidParameterError(f"side must be 'right' or 'left', got {side!r}") from None
    out = np.eye(4)
    out[:3, :3] = HIP_ROTATION
    out[0, 3] = sign * model.hip_half_width
    return out


def leg_frames(model: BipedModel, q: ArrayLike) -> NDArray:
    """The four frames of each leg in the base frame, shape (..., 2, 4, 4, 4): leg, frame, 4x4.

    Frames ``[hip, knee, ankle, foot end]`` = ``[^0A_1, ^0A_2, ^0A_3, ^0A_3f]``
    for the right leg (eqs. 3.7–3.10) and ``[^0A_4, ^0A_5, ^0A_6, ^0A_6f]`` for
    the left (eqs. 3.17–3.20), each the running product of the DH matrices
    (3.1)–(3.3) and (3.11)–(3.13).

    Parameters
    ----------
    model : BipedModel
        Link lengths and hip half-width.
    q : array_like, shape (..., 6)
        Joint angles (rad), ``[right hip, knee, ankle, left hip, knee, ankle]``.

    Returns
    -------
    ndarray, shape (..., 2, 4, 4, 4)
        Axes: leg (0 right, 1 left), frame (:data:`FRAME_NAMES`), 4x4 transform.

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> q = np.radians([30, -60, 20, 0, 0, 0])
    >>> leg_frames(load_biped(), q)[0, 1].round(4) + 0.0  # ^0A_2, eq. (3.8) at theta1 = 30 deg
    array([[ 0.    ,  0.    ,  1.    ,  0.1   ],
           [ 0.5   ,  0.866 ,  0.    ,  0.1284],
           [-0.866 ,  0.5   ,  0.    , -0.2224],
           [ 0.    ,  0.    ,  0.    ,  1.    ]])
    >>> leg_frames(load_biped(), np.zeros((10, 6))).shape
    (10, 2, 4, 4, 4)
    """
    a = as_joint_array(q, "q")
    batch = a.shape[:-1]
    out = np.empty(batch + (2, 4, 4, 4))
    for leg, side in enumerate(("right", "left")):
        lengths = model.legs[leg].lengths
        frame = np.broadcast_to(hip_transform(model, side), batch + (4, 4))
        out[..., leg, 0, :, :] = frame
        for j in range(3):
            frame = frame @ dh_transform(a[..., 3 * leg + j], 0.0, lengths[j], 0.0)
            out[..., leg, j + 1, :, :] = frame
    return out


def joint_positions(model: BipedModel, q: ArrayLike) -> NDArray:
    """Hip joint, knee, ankle and foot end of each leg, shape (..., 2, 4, 3) (eqs. 3.7–3.10, 3.17–3.20).

    The translation columns of :func:`leg_frames`.

    Parameters
    ----------
    model : BipedModel
        Link lengths and hip half-width.
    q : array_like, shape (..., 6)
        Joint angles (rad).

    Returns
    -------
    ndarray, shape (..., 2, 4, 3)
        Axes: leg (0 right, 1 left), point (:data:`FRAME_NAMES`), (x0, y0, z0) in m.

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> joint_positions(load_biped(), np.zeros(6))[1, 3].round(4)  # left foot end, legs hanging
    array([-0.1   ,  0.    , -0.5648])
    """
    return leg_frames(model, q)[..., :3, 3]


def com_positions(model: BipedModel, q: ArrayLike) -> NDArray:
    """Centres of mass of thigh, shank and foot of each leg, shape (..., 2, 3, 3).

    ``r_ci = ^0A_{i+1} [-l_i + l_ci, 0, 0, 1]^T``: frame i+1 sits at the
    distal end of link i (eqs. 3.25, 3.29, 3.33 and 3.63, 3.67, 3.71).

    Parameters
    ----------
    model : BipedModel
        Link lengths, centre-of-mass distances and hip half-width.
    q : array_like, shape (..., 6)
        Joint angles (rad).

    Returns
    -------
    ndarray, shape (..., 2, 3, 3)
        Axes: leg, link (thigh, shank, foot), (x0, y0, z0) in m.

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> com_positions(load_biped(), np.radians([30, -60, 20, 0, 0, 0]))[0].round(4)  # right leg
    array([[ 0.1   ,  0.0642, -0.1112],
           [ 0.1   ,  0.0714, -0.3211],
           [ 0.1   ,  0.0081, -0.4554]])
    """
    frames = leg_frames(model, q)
    out = np.empty(frames.shape[:-4] + (2, 3, 3))
    for leg in range(2):
        for i, seg in enumerate(model.legs[leg].segments):
            local = np.array([seg.com - seg.length, 0.0, 0.0, 1.0])
            out[..., leg, i, :] = (frames[..., leg, i + 1, :, :] @ local)[..., :3]
    return out


def link_angles(q: ArrayLike) -> NDArray:
    """Absolute angles of thigh, shank and foot from the downward vertical, (..., 2, 3).

    ``(theta1, theta1 + theta2, theta1 + theta2 + theta3)`` per leg, positive
    rotating about +x0: the angles of the rotations in (3.8)–(3.10) and
    (3.18)–(3.20).

    Parameters
    ----------
    q : array_like, shape (..., 6)
        Joint angles (rad).

    Returns
    -------
    ndarray, shape (..., 2, 3)
        Axes: leg, link (thigh, shank, foot); rad.

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> np.degrees(link_angles(np.radians([30, -60, 20, 0, 0, 0]))).round(6)
    array([[ 30., -30., -10.],
           [  0.,   0.,   0.]])
    """
    a = as_joint_array(q, "q")
    return np.cumsum(a.reshape(a.shape[:-1] + (2, 3)), axis=-1)


def sagittal_points(model: BipedModel, q: ArrayLike) -> NDArray:
    """Knee and ankle of each leg in the sagittal plane, hip at the origin, shape (..., 2, 2, 2).

    Eqs. (5.1)–(5.2) of the biped thesis (parentheses of (5.2) balanced):
    ``x_knee = l1 sin(th_i)``, ``y_knee = -l1 cos(th_i)``,
    ``x_ankle = l2 sin(th_i + th_j) + l1 sin(th_i)``,
    ``y_ankle = -l2 cos(th_i + th_j) - l1 cos(th_i)``, with x forward (y0) and
    y up (z0), (i, j) = (1, 2) for the right leg and (4, 5) for the left
    (docs/deviations.md, B7).

    Parameters
    ----------
    model : BipedModel
        Thigh and shank lengths.
    q : array_like, shape (..., 6)
        Joint angles (rad).

    Returns
    -------
    ndarray, shape (..., 2, 2, 2)
        Axes: leg, point (knee, ankle), (x forward, y up) in m, relative to the leg's hip joint.

    Raises
    ------
    InvalidParameterError
        ``q`` is not (..., 6) or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.biped import load_biped
    >>> sagittal_points(load_biped(), np.radians([30, -60, 20, 0, 0, 0]))[0].round(4)  # right knee, ankle
    array([[ 0.1284, -0.2224],
           [ 0.0144, -0.4198]])
    """
    angles = link_angles(q)
    out = np.empty(angles.shape[:-1] + (2, 2))
    for leg in range(2):
        l1, l2 = model.legs[leg].thigh.length, model.legs[leg].shank.length
        th1, th12 = angles[..., leg, 0], angles[..., leg, 1]
        out[..., leg, 0, 0] = l1 * np.sin(th1)
        out[..., leg, 0, 1] = -l1 * np.cos(th1)
        out[..., leg, 1, 0] = l2 * np.sin(th12) + l1 * np.sin(th1)
        out[..., leg, 1, 1] = -l2 * np.cos(th12) - l1 * np.cos(th1)
    return out
