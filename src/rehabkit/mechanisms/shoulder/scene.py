"""Geometry for drawing the mechanism: axes, arm and link arcs on the unit sphere, ready to plot.

The plotting code only draws: every point here is computed from the kinematics. On the unit sphere each link is
the great-circle arc between its two joint axes (link 1 from a0 to b_j, link 2 from b_j to d_j, link 3 from d_j to
the arm point e_j); the arm (the virtual link 4) is the segment from the centre O to e_j.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINT_LABELS, PRECISION_POINTS, ShoulderGeometry
from rehabkit.mechanisms.shoulder.kinematics import chain_positions

__all__ = [
    "SceneFrame",
    "MechanismScene",
    "SolvedMechanism",
    "great_circle_arc",
    "mechanism_scene",
    "scene_from_angles",
]


def great_circle_arc(u: ArrayLike, v: ArrayLike, n_points: int = 33) -> NDArray:
    """``(n_points, 3)`` points on the unit sphere along the shorter great circle from ``u`` to ``v`` (slerp).

    For antipodal ``u, v`` any half great circle is shortest; the one through a direction normal to ``u`` is taken.

    Parameters
    ----------
    u, v : array_like, shape (3,)
        The ends (any non-zero length).
    n_points : int
        Points on the arc, ends included.

    Returns
    -------
    ndarray, shape (n_points, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.shoulder.scene import great_circle_arc
    >>> np.round(great_circle_arc([1, 0, 0], [0, 2, 0], 3), 6).tolist()
    [[1.0, 0.0, 0.0], [0.707107, 0.707107, 0.0], [0.0, 1.0, 0.0]]
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    u = u / np.linalg.norm(u)
    v = v / np.linalg.norm(v)
    angle = float(np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v))
    t = np.linspace(0.0, 1.0, n_points)[:, None]
    if angle < 1e-12:
        return np.repeat(u[None, :], n_points, axis=0)
    w = v - u * (u @ v)
    if np.linalg.norm(w) < 1e-12:  # antipodal: turn about any normal
        w = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    w /= np.linalg.norm(w)
    return np.cos(angle * t) * u + np.sin(angle * t) * w


@dataclass(frozen=True, eq=False)
class SceneFrame:
    """One configuration: unit axes, arm direction, and the three link arcs (each ``(n_points, 3)``).

    Attributes
    ----------
    label : str
    angles : ndarray, shape (3,)
        ``(phi, eta, mu)`` (rad).
    a0, b, d, e : ndarray, shape (3,)
        The axes and the arm direction at this configuration.
    link_arcs : tuple of ndarray
        Links 1, 2, 3 as great-circle polylines: a0 to b, b to d, d to e.
    target : ndarray, shape (3,), optional
        The direction the arm should reach here (a precision point).

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.scene import scene_from_angles
    >>> frame = scene_from_angles(load_shoulder("thesis-static-4"), [[0.1, 0.2, 0.3]], n_points=5).frames[0]
    >>> frame.label, [arc.shape for arc in frame.link_arcs]
    ('configuration 1', [(5, 3), (5, 3), (5, 3)])
    """

    label: str
    angles: NDArray
    a0: NDArray
    b: NDArray
    d: NDArray
    e: NDArray
    link_arcs: tuple[NDArray, NDArray, NDArray]
    target: NDArray | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values: the attributes, angles in degrees (``angles_deg``).

        Returns
        -------
        dict
        """
        return {
            "label": self.label,
            "angles_deg": np.degrees(self.angles).tolist(),
            "a0": self.a0.tolist(),
            "b": self.b.tolist(),
            "d": self.d.tolist(),
            "e": self.e.tolist(),
            "link_arcs": [arc.tolist() for arc in self.link_arcs],
            "target": None if self.target is None else self.target.tolist(),
        }


@dataclass(frozen=True, eq=False)
class MechanismScene:
    """The centre O, the sphere radius (1: the unit-sphere model) and one frame per configuration.

    Attributes
    ----------
    centre : ndarray, shape (3,)
    radius : float
    frames : list of SceneFrame

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.scene import scene_from_angles
    >>> scene = scene_from_angles(load_shoulder("thesis-static-4"), [[0.0, 0.0, 0.0], [0.1, 0.2, 0.3]])
    >>> scene.radius, len(scene.frames), sorted(scene.as_dict())
    (1.0, 2, ['centre', 'frames', 'radius'])
    """

    centre: NDArray
    radius: float
    frames: list[SceneFrame]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values: ``centre``, ``radius`` and ``frames`` (each :meth:`SceneFrame.as_dict`).

        Returns
        -------
        dict
        """
        return {"centre": self.centre.tolist(), "radius": self.radius, "frames": [f.as_dict() for f in self.frames]}


class SolvedMechanism(Protocol):
    """What :func:`mechanism_scene` reads of a synthesis solution (a kinematic or a static one).

    Attributes
    ----------
    geometry : ShoulderGeometry
        The mechanism.
    phi, eta, mu : ndarray, shape (n,)
        Its joint angles (rad) at the n precision points.
    precision_points : ndarray, shape (n, 3)
    """

    @property
    def geometry(self) -> ShoulderGeometry:
        """The mechanism."""

    phi: NDArray
    eta: NDArray
    mu: NDArray
    precision_points: NDArray


def scene_from_angles(
    geometry: ShoulderGeometry,
    angles: ArrayLike,
    labels: list[str] | None = None,
    targets: ArrayLike | None = None,
    n_points: int = 33,
) -> MechanismScene:
    """Frames for joint angles ``angles`` (m, 3) = ``(phi, eta, mu)`` (rad) of ``geometry``.

    ``targets`` (m, 3), if given, are the directions the arm should reach (e.g. the precision points), stored with
    each frame for drawing next to the arm.

    Parameters
    ----------
    geometry : ShoulderGeometry
    angles : array_like, shape (m, 3)
        Joint angles (rad).
    labels : list of str, optional
        One per configuration; default "configuration 1", ...
    targets : array_like, shape (m, 3), optional
    n_points : int
        Points per link arc (at least 2).

    Returns
    -------
    MechanismScene

    Raises
    ------
    InvalidParameterError
        ``angles`` is not (m, 3), or ``n_points < 2``.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.geometry import load_shoulder
    >>> from rehabkit.mechanisms.shoulder.scene import scene_from_angles
    >>> scene = scene_from_angles(load_shoulder("thesis-static-4"), [[0.1, 0.2, 0.3]], labels=["a pose"])
    >>> scene.frames[0].label
    'a pose'
    """
    q = np.atleast_2d(np.asarray(angles, dtype=float))
    if q.ndim != 2 or q.shape[1] != 3:
        raise InvalidParameterError(f"angles must be an (m, 3) array of (phi, eta, mu), got shape {q.shape}")
    if n_points < 2:
        raise InvalidParameterError(f"an arc needs at least 2 points, got n_points = {n_points}")
    tg = None if targets is None else np.atleast_2d(np.asarray(targets, dtype=float))
    pos = chain_positions(geometry, q[:, 0], q[:, 1], q[:, 2])
    frames = []
    for i in range(q.shape[0]):
        b, d, e = pos.b[i], pos.d[i], pos.e[i]
        frames.append(
            SceneFrame(
                label=labels[i] if labels is not None else f"configuration {i + 1}",
                angles=q[i],
                a0=geometry.a0.copy(),
                b=b,
                d=d,
                e=e,
                link_arcs=(
                    great_circle_arc(geometry.a0, b, n_points),
                    great_circle_arc(b, d, n_points),
                    great_circle_arc(d, e, n_points),
                ),
                target=None if tg is None else tg[i] / np.linalg.norm(tg[i]),
            )
        )
    return MechanismScene(centre=np.zeros(3), radius=1.0, frames=frames)


def mechanism_scene(solution: SolvedMechanism, n_points: int = 33) -> MechanismScene:
    """Frames of a synthesis solution at each of its precision points (a kinematic or static solution).

    Parameters
    ----------
    solution : SolvedMechanism
        Needs ``geometry``, ``phi``, ``eta``, ``mu`` (per precision point) and ``precision_points``, as
        :class:`~rehabkit.mechanisms.shoulder.synthesis.KinematicSolution` and
        :class:`~rehabkit.mechanisms.shoulder.static_synthesis.StaticSolution` have.
    n_points : int
        Points per link arc.

    Returns
    -------
    MechanismScene
        One frame per precision point, labelled ``e_1j (label)`` for the thesis's points.

    Examples
    --------
    >>> from rehabkit.mechanisms.shoulder.scene import mechanism_scene
    >>> from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic
    >>> scene = mechanism_scene(synthesize_kinematic(seed=2, n_solutions=1)[0])
    >>> [frame.label for frame in scene.frames][:2]
    ['e_11 (initial position)', 'e_12 (abduction)']
    """
    pts = np.asarray(solution.precision_points, dtype=float)
    n = pts.shape[0]
    if pts.shape == PRECISION_POINTS.shape and np.allclose(pts, PRECISION_POINTS):
        labels = [f"e_1{j + 1} ({PRECISION_POINT_LABELS[j]})" for j in range(n)]
    else:
        labels = [f"e_1{j + 1}" for j in range(n)]
    angles = np.column_stack([solution.phi, solution.eta, solution.mu])
    return scene_from_angles(solution.geometry, angles, labels, pts, n_points)
