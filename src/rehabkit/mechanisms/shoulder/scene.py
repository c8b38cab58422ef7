"""Geometry for drawing the mechanism: axes, arm and link arcs on the unit sphere, ready to plot.

The plotting code only draws: every point here is computed from the kinematics. On the unit sphere each link is
the great-circle arc between its two joint axes (link 1 from a0 to b_j, link 2 from b_j to d_j, link 3 from d_j to
the arm point e_j); the arm (the virtual link 4) is the segment from the centre O to e_j.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.shoulder.geometry import PRECISION_POINT_LABELS, PRECISION_POINTS, ShoulderGeometry
from rehabkit.mechanisms.shoulder.kinematics import chain_positions

__all__ = ["SceneFrame", "MechanismScene", "great_circle_arc", "mechanism_scene", "scene_from_angles"]


def great_circle_arc(u: ArrayLike, v: ArrayLike, n_points: int = 33) -> NDArray:
    """``(n_points, 3)`` points on the unit sphere along the shorter great circle from ``u`` to ``v`` (slerp).

    For antipodal ``u, v`` any half great circle is shortest; the one through a direction normal to ``u`` is taken.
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
    """One configuration: unit axes, arm direction, and the three link arcs (each ``(n_points, 3)``)."""

    label: str
    angles: NDArray
    a0: NDArray
    b: NDArray
    d: NDArray
    e: NDArray
    link_arcs: tuple[NDArray, NDArray, NDArray]
    target: NDArray | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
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
    """The centre O, the sphere radius (1: the unit-sphere model) and one frame per configuration."""

    centre: NDArray
    radius: float
    frames: list[SceneFrame]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return {"centre": self.centre.tolist(), "radius": self.radius, "frames": [f.as_dict() for f in self.frames]}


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


def mechanism_scene(solution: Any, n_points: int = 33) -> MechanismScene:
    """Frames of a synthesis solution at each of its precision points (a kinematic or static solution).

    ``solution`` needs ``geometry``, ``phi``, ``eta``, ``mu`` (per precision point) and ``precision_points``, as
    :class:`~rehabkit.mechanisms.shoulder.synthesis.KinematicSolution` and
    :class:`~rehabkit.mechanisms.shoulder.static_synthesis.StaticSolution` have.
    """
    pts = np.asarray(solution.precision_points, dtype=float)
    n = pts.shape[0]
    if pts.shape == PRECISION_POINTS.shape and np.allclose(pts, PRECISION_POINTS):
        labels = [f"e_1{j + 1} ({PRECISION_POINT_LABELS[j]})" for j in range(n)]
    else:
        labels = [f"e_1{j + 1}" for j in range(n)]
    angles = np.column_stack([solution.phi, solution.eta, solution.mu])
    return scene_from_angles(solution.geometry, angles, labels, pts, n_points)
