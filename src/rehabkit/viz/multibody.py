"""Pictures of the ankle robot's multibody scene at moments of a run.

MuJoCo's offscreen renderer draws the MJCF scene (headless machines: EGL,
selected by ``MUJOCO_GL=egl``, which :mod:`rehabkit.multibody.engine` sets by
default). Where no OpenGL context can be made, a matplotlib 3D drawing of the
same bodies (post, platform, rods, carriages) from the same geometry stands
in, and the figure says which it is.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rehabkit.io import save_figure

if TYPE_CHECKING:
    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopResult
    from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode

__all__ = ["ankle_frames"]


def _mujoco_images(mm, poses, size):
    import mujoco

    from rehabkit.multibody.ankle import set_ankle_pose

    renderer = mujoco.Renderer(mm.model, size[1], size[0])
    images = []
    try:
        for pose in poses:
            set_ankle_pose(mm, pose)
            renderer.update_scene(mm.data, camera="view")
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    return images


def _draw_matplotlib(ax, geometry, mode, pose):
    from rehabkit.mechanisms.ankle.kinematics import platform_outline, platform_points, solve_inverse_kinematics

    pts = platform_points(geometry, pose)
    q = solve_inverse_kinematics(geometry, mode, pose, allow_beyond_range=True)
    guide = geometry.guide_points(q)
    outline = platform_outline(geometry, pose)
    plate = np.vstack([outline, outline[:1]])  # closed

    def xyz(p):  # draw with the post (Y) up
        p = np.atleast_2d(p)
        return p[:, 0], p[:, 2], p[:, 1]

    ax.plot(*xyz(plate), color="tab:blue", linewidth=2)
    ax.plot(*xyz(np.array([[0, -geometry.c - 0.02, 0], [0, 0, 0]])), color="0.4", linewidth=4)
    for i in range(2):
        ax.plot(*xyz(np.array([guide[i], pts[i]])), color="tab:orange", linewidth=2)
        ax.scatter(*xyz(guide[i]), color="0.5", s=60, marker="s")
        ax.plot(*xyz(np.array([[geometry.guide_x[i], -geometry.c, -0.15], [geometry.guide_x[i], -geometry.c, 0.16]])),
                color="0.8", linewidth=1)  # fmt: skip
    ax.set_xlim(-0.2, 0.2)
    ax.set_ylim(-0.15, 0.25)
    ax.set_zlim(-0.15, 0.15)
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Z (m)")
    ax.set_zlabel("Y (m)")


def ankle_frames(
    result: ClosedLoopResult,
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    path: str | Path,
    count: int = 4,
    size: tuple[int, int] = (480, 360),
) -> tuple[Path, str]:
    """``count`` pictures of the robot at evenly spaced moments of ``result`` as one PNG; returns (path, renderer).

    The poses are the plant's recorded platform angles, with the rods and carriages assembled exactly.

    Parameters
    ----------
    result : ClosedLoopResult
        A closed-loop run of the ankle robot (on either plant).
    geometry : AnkleGeometry
        The robot that ran.
    mode : OperatingMode or int
        Its operating mode.
    path : str or Path
        The PNG to write.
    count : int, optional
        Number of moments, first and last included.
    size : tuple of int, optional
        ``(width, height)`` of each MuJoCo picture in pixels.

    Returns
    -------
    path : Path
        The PNG.
    renderer : str
        ``"MuJoCo (offscreen)"``, or the matplotlib stand-in where no OpenGL context can be made.

    Raises
    ------
    InvalidParameterError
        An unknown mode, or one the geometry does not support.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.closed_loop import run_closed_loop
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3, 0.2),), repetitions=1,
    ...                         rate=10.0)
    >>> geometry = load_ankle("prototype")
    >>> result = run_closed_loop(geometry, 1, prog.reference())
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path, renderer = ankle_frames(result, geometry, 1, Path(folder) / "frames.png", count=2)
    >>> path.name, renderer.split()[0] in ("MuJoCo", "matplotlib")
    ('frames.png', True)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rehabkit.mechanisms.ankle.geometry import check_mode

    m = check_mode(geometry, mode)
    n = result.time.size
    idx = np.unique(np.linspace(0, n - 1, count).astype(int))
    poses = result.platform_angles[idx]
    images, renderer = None, "MuJoCo (offscreen)"
    try:
        from rehabkit.multibody.ankle import build_ankle

        images = _mujoco_images(build_ankle(geometry, m), poses, size)
    except Exception:  # no OpenGL context on this machine: draw the same bodies with matplotlib
        renderer = "matplotlib (no OpenGL context for MuJoCo's renderer)"
    fig = plt.figure(figsize=(4 * len(idx), 3.4))
    for k, (i, pose) in enumerate(zip(idx, poses)):
        title = f"t = {result.time[i]:.2f} s, psi = ({', '.join(f'{v:.1f}' for v in np.degrees(pose))}) deg"
        if images is not None:
            ax = fig.add_subplot(1, len(idx), k + 1)
            ax.imshow(images[k])
            ax.axis("off")
        else:
            ax = fig.add_subplot(1, len(idx), k + 1, projection="3d")
            _draw_matplotlib(ax, geometry, m, pose)
        ax.set_title(title, fontsize=8)
    fig.suptitle(f"Multibody scene ({renderer})", fontsize=10)
    fig.tight_layout()
    out = save_figure(fig, Path(path))
    plt.close(fig)
    return out, renderer
