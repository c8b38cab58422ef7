"""3D pictures of the shoulder mechanism at its precision points: PNG (matplotlib) and interactive HTML (plotly)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rehabkit.io import atomic_write_text, save_figure

if TYPE_CHECKING:
    from rehabkit.mechanisms.shoulder.scene import MechanismScene

__all__ = ["plot_mechanism_png", "mechanism_html"]

_COLORS = ("#2d6cdf", "#27ae60", "#e67e22")


def plot_mechanism_png(scene: MechanismScene, path: str | Path, title: str = "Shoulder mechanism") -> Path:
    """One 3D panel per frame of a :class:`~rehabkit.mechanisms.shoulder.scene.MechanismScene`.

    Each panel draws the unit sphere, the three link arcs, the axes a0, b and
    d, the arm and, when the frame has one, its precision point; up to four
    panels per row.

    Parameters
    ----------
    scene : MechanismScene
        The frames to draw.
    path : str or Path
        The PNG to write.
    title : str, optional
        The figure's title.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
    >>> from rehabkit.mechanisms.shoulder.scene import scene_from_angles
    >>> geometry = ShoulderGeometry(b1=[0.0, 0.6, 0.8], d1=[0.6, 0.0, 0.8], name="example")
    >>> scene = scene_from_angles(geometry, [[0.0, 0.0, 0.0], [0.3, -0.2, 0.5]], labels=["home", "moved"])
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     png = plot_mechanism_png(scene, Path(folder) / "mechanism.png")
    ...     header = png.read_bytes()[:4]
    >>> png.name, header
    ('mechanism.png', b'\x89PNG')
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = scene.frames
    cols = min(4, len(frames))
    rows = int(np.ceil(len(frames) / cols))
    fig = plt.figure(figsize=(3.6 * cols, 3.4 * rows))
    u, v = np.mgrid[0 : np.pi : 13j, 0 : 2 * np.pi : 25j]
    for k, f in enumerate(frames):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        ax.plot_wireframe(np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u), color="0.85", linewidth=0.4)
        for arc, color, name in zip(f.link_arcs, _COLORS, ("link 1", "link 2", "link 3")):
            ax.plot(*arc.T, color=color, linewidth=3, label=name)
        for vec, color in ((f.a0, "0.3"), (f.b, _COLORS[0]), (f.d, _COLORS[1])):
            ax.plot([0, vec[0]], [0, vec[1]], [0, vec[2]], color=color, linewidth=1)
        ax.plot([0, f.e[0]], [0, f.e[1]], [0, f.e[2]], color="#c0392b", linewidth=3, label="arm")
        if f.target is not None:
            ax.scatter(*f.target, color="k", s=20)
        ax.set_title(f.label, fontsize=9)
        ax.set_box_aspect((1, 1, 1))
        for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setter(-1.05, 1.05)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([])
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title)
    fig.tight_layout()
    out = save_figure(fig, Path(path))
    plt.close(fig)
    return out


def mechanism_html(scene: MechanismScene, path: str | Path, title: str = "Shoulder mechanism") -> Path:
    """A self-contained interactive HTML page (plotly.js embedded, nothing fetched): a slider over the frames.

    Parameters
    ----------
    scene : MechanismScene
        The frames, one slider step each (labelled by the frame's label).
    path : str or Path
        The page to write (atomically).
    title : str, optional
        The page's title.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rehabkit.mechanisms.shoulder.geometry import ShoulderGeometry
    >>> from rehabkit.mechanisms.shoulder.scene import scene_from_angles
    >>> geometry = ShoulderGeometry(b1=[0.0, 0.6, 0.8], d1=[0.6, 0.0, 0.8], name="example")
    >>> scene = scene_from_angles(geometry, [[0.0, 0.0, 0.0], [0.3, -0.2, 0.5]], labels=["home", "moved"])
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     page = mechanism_html(scene, Path(folder) / "mechanism.html").read_text(encoding="utf-8")
    >>> page.startswith("<!doctype html>"), '"label":"moved"' in page.replace(" ", "")
    (True, True)
    """
    import plotly.graph_objects as go

    def traces(f):
        out = []
        for arc, color, name in zip(f.link_arcs, _COLORS, ("link 1", "link 2", "link 3")):
            out.append(go.Scatter3d(x=arc[:, 0], y=arc[:, 1], z=arc[:, 2], mode="lines", name=name,
                                    line={"color": color, "width": 8}))  # fmt: skip
        for vec, color, name in ((f.a0, "#555", "a0"), (f.b, _COLORS[0], "b"), (f.d, _COLORS[1], "d"),
                                 (f.e, "#c0392b", "arm")):  # fmt: skip
            out.append(go.Scatter3d(x=[0, vec[0]], y=[0, vec[1]], z=[0, vec[2]], mode="lines", name=name,
                                    line={"color": color, "width": 6 if name == "arm" else 3}))  # fmt: skip
        target = f.target if f.target is not None else f.e
        out.append(go.Scatter3d(x=[target[0]], y=[target[1]], z=[target[2]], mode="markers", name="precision point",
                                marker={"size": 5, "color": "black"}))  # fmt: skip
        return out

    frames = scene.frames
    fig = go.Figure(
        data=traces(frames[0]), frames=[go.Frame(data=traces(f), name=str(k)) for k, f in enumerate(frames)]
    )
    fig.update_layout(
        title=title,
        scene={"aspectmode": "cube", **{ax: {"range": [-1.1, 1.1]} for ax in ("xaxis", "yaxis", "zaxis")}},
        sliders=[
            {
                "steps": [
                    {
                        "label": f.label,
                        "method": "animate",
                        "args": [[str(k)], {"mode": "immediate", "frame": {"duration": 0, "redraw": True}}],
                    }
                    for k, f in enumerate(frames)
                ]
            }
        ],  # fmt: skip
    )
    return atomic_write_text(Path(path), fig.to_html(include_plotlyjs=True, full_html=True))
