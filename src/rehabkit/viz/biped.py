"""Plots and a stick-figure animation of a biped run (the outputs of biped thesis Table 5.1).

Examples
--------
>>> import tempfile
>>> from rehabkit.mechanisms.biped.simulation import position_experiment
>>> from rehabkit.viz.biped import plot_biped_run
>>> run = position_experiment(duration=0.2)
>>> with tempfile.TemporaryDirectory() as folder:
...     names = [p.name for p in plot_biped_run(run, folder)]
>>> names
['joint_angles.png', 'errors.png', 'torques.png', 'motors.png', 'sagittal_patterns.png']
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rehabkit.io import atomic_write_with, save_figure
from rehabkit.viz._series import envelope

if TYPE_CHECKING:
    from rehabkit.mechanisms.biped.simulation import BipedRun

__all__ = ["plot_biped_run", "animate_biped"]

_JOINTS = ("hip", "knee", "ankle")
_LEGS = ("right", "left")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _per_joint(plt, run, values, ylabel, title, reference=None, ref_label="desired", label="output"):
    fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    t = run.time
    for leg in range(2):
        for j in range(3):
            ax = axes[j, leg]
            k = 3 * leg + j
            if reference is not None:
                ax.plot(*envelope(t, reference[:, k]), "--", color="tab:red", linewidth=1, label=ref_label)
            ax.plot(*envelope(t, values[:, k]), color="tab:blue", linewidth=1, label=label)
            ax.set_title(f"{_LEGS[leg]} {_JOINTS[j]}", fontsize=9)
            ax.set_ylabel(ylabel, fontsize=8)
            if run.stop_time is not None:
                ax.axvline(run.stop_time, color="k", linestyle=":", linewidth=1)
            if j == 0 and leg == 0 and reference is not None:
                ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_biped_run(run: BipedRun, out_dir: str | Path) -> list[Path]:
    """Joint angles against references, errors, controller torques, motor signals and the sagittal knee/ankle
    patterns (thesis Figs. 5.2-5.35) as PNG files in ``out_dir``.

    The knee and ankle paths are those of eqs. (5.1)–(5.2)
    (:func:`rehabkit.mechanisms.biped.kinematics.sagittal_points`); a dotted
    line marks where the supervisor stopped the run.

    Parameters
    ----------
    run : BipedRun
        A run of :func:`rehabkit.mechanisms.biped.simulation.simulate`.
    out_dir : str or Path
        The folder (created if needed).

    Returns
    -------
    list of Path
        ``joint_angles.png``, ``errors.png``, ``torques.png``, ``motors.png``, ``sagittal_patterns.png``.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.mechanisms.biped.simulation import position_experiment
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     paths = plot_biped_run(position_experiment(duration=0.2), folder)
    ...     sizes = [p.stat().st_size > 0 for p in paths]
    >>> len(paths), all(sizes)
    (5, True)
    """
    from rehabkit.mechanisms.biped.kinematics import sagittal_points

    plt = _pyplot()
    out = Path(out_dir)
    deg = np.degrees
    paths = []
    fig = _per_joint(plt, run, deg(run.q), "angle (deg)", f"Joint angles ({run.experiment})", deg(run.reference[:, :6]))
    paths.append(save_figure(fig, out / "joint_angles.png"))
    plt.close(fig)
    fig = _per_joint(plt, run, deg(run.error), "q_d - q (deg)", "Position errors")
    paths.append(save_figure(fig, out / "errors.png"))
    plt.close(fig)
    fig = _per_joint(plt, run, run.torque, "torque (N m)", "Controller torques (PD + gravity compensation)")
    paths.append(save_figure(fig, out / "torques.png"))
    plt.close(fig)
    signals = run.motor_signals()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for k, s in enumerate(signals):
        leg, j = divmod(k, 3)
        axes[0, leg].plot(*envelope(run.time, s.voltage), label=_JOINTS[j])
        axes[1, leg].plot(*envelope(run.time, s.current), label=_JOINTS[j])
    for leg in range(2):
        axes[0, leg].set_title(f"{_LEGS[leg]} leg motors ({run.motor_mode})", fontsize=9)
        axes[0, leg].set_ylabel("voltage (V)")
        axes[1, leg].set_ylabel("current (A)")
        axes[1, leg].set_xlabel("time (s)")
        axes[0, leg].legend(fontsize=7)
    fig.tight_layout()
    paths.append(save_figure(fig, out / "motors.png"))
    plt.close(fig)
    pts = sagittal_points(run.model, run.q)  # (n, leg, knee/ankle, xy)
    fig, ax = plt.subplots(figsize=(6, 6))
    for leg, style in ((0, "-"), (1, "--")):
        ax.plot(pts[:, leg, 0, 0], pts[:, leg, 0, 1], style, color="tab:red", label=f"{_LEGS[leg]} knee")
        ax.plot(pts[:, leg, 1, 0], pts[:, leg, 1, 1], style, color="tab:blue", label=f"{_LEGS[leg]} ankle")
    ax.plot([0], [0], "ko", label="hip")
    ax.set_aspect("equal")
    ax.set_xlabel("forward (m)")
    ax.set_ylabel("up (m)")
    ax.set_title("Knee and ankle paths in the sagittal plane (eqs. 5.1-5.2)")
    ax.legend(fontsize=7)
    paths.append(save_figure(fig, out / "sagittal_patterns.png"))
    plt.close(fig)
    return paths


def animate_biped(run: BipedRun, path: str | Path, fps: int = 10, max_frames: int = 150) -> Path:
    """A stick-figure GIF of the two legs in the sagittal plane (forward to the right), desired pose dashed.

    Written atomically: a partial file never replaces a finished one.

    Parameters
    ----------
    run : BipedRun
        A run of :func:`rehabkit.mechanisms.biped.simulation.simulate`.
    path : str or Path
        The GIF (its folder is created if needed).
    fps : int, optional
        Frames per second of the GIF; the run is sampled at that rate of its own time.
    max_frames : int, optional
        At most this many frames, evenly spread over the run.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rehabkit.mechanisms.biped.simulation import position_experiment
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     gif = animate_biped(position_experiment(duration=0.3), Path(folder) / "exp1.gif", max_frames=3)
    ...     header = gif.read_bytes()[:6]
    >>> gif.name, header
    ('exp1.gif', b'GIF89a')
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    from rehabkit.mechanisms.biped.kinematics import joint_positions

    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = run.time.size
    step = max(1, int(round(1.0 / (fps * (run.time[1] - run.time[0]))))) if n > 1 else 1
    idx = np.arange(0, n, step)
    if idx.size > max_frames:
        idx = idx[np.linspace(0, idx.size - 1, max_frames).astype(int)]
    actual = joint_positions(run.model, run.q[idx])[..., 1:]  # (f, leg, 4 points, (y, z))
    desired = joint_positions(run.model, run.reference[idx, :6])[..., 1:]
    reach = sum(s.length for s in run.model.right.segments) * 1.1
    fig, ax = plt.subplots(figsize=(4, 4), dpi=72)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, 0.25 * reach)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.8", linewidth=0.8)
    ax.set_xlabel("forward (m)")
    ax.set_ylabel("up (m)")
    colors = ("tab:blue", "tab:orange")
    lines = [ax.plot([], [], "-o", color=colors[leg], linewidth=3, markersize=4, label=f"{_LEGS[leg]} leg")[0]
             for leg in range(2)]  # fmt: skip
    ghosts = [ax.plot([], [], "--", color=colors[leg], linewidth=1, alpha=0.6)[0] for leg in range(2)]
    title = ax.set_title("")
    ax.legend(loc="upper right", fontsize=7)

    def draw(f):
        for leg in range(2):
            lines[leg].set_data(actual[f, leg, :, 0], actual[f, leg, :, 1])
            ghosts[leg].set_data(desired[f, leg, :, 0], desired[f, leg, :, 1])
        title.set_text(f"{run.experiment}: t = {run.time[idx[f]]:.2f} s")
        return (*lines, *ghosts, title)

    anim = FuncAnimation(fig, draw, frames=idx.size, blit=True)
    try:
        atomic_write_with(path, lambda tmp: anim.save(tmp, writer=PillowWriter(fps=fps)))
    finally:
        plt.close(fig)
    return path
