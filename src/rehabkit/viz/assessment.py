"""Plots of an assessment on the ankle robot: torque against angle per direction, and the stretch reflex."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rehabkit.io import save_figure
from rehabkit.mechanisms.ankle.assessment import Assessment

__all__ = ["plot_assessment"]


def plot_assessment(assessment: Assessment, out_dir: str | Path) -> list[Path]:
    """``range_of_motion.png`` and, with spasticity ramps, ``spasticity.png`` in ``out_dir``.

    The first shows, per direction, the resisting torque the robot estimated against the angle of the slow ramp
    (and the simulated patient's true torque, dashed), the threshold and the range of motion found; the second,
    per stretched direction, the velocity-dependent resistance against the stretch speed with the reflex's fitted
    line, and against the angle at each speed.

    Parameters
    ----------
    assessment : Assessment
    out_dir : str or Path

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.assessment import AssessmentOptions, assess_patient
    >>> from rehabkit.patient import load_patient
    >>> options = AssessmentOptions(axes=(0,), spasticity=False)
    >>> a = assess_patient(load_ankle("prototype"), 1, load_patient("stiff"), options)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     [p.name for p in plot_assessment(a, folder)]
    ['range_of_motion.png']
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    files = []
    n = max(1, len(assessment.directions))
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
    for ax, d in zip(axes[0], assessment.directions, strict=False):
        moved = np.degrees(d.angles)
        ax.plot(moved, d.torques, label="estimated (no force sensor)")
        ax.plot(moved, d.true_torques, "--", label="simulated patient (true)")
        ax.axhline(assessment.threshold, color="grey", lw=0.8)
        if d.reached_threshold:
            ax.axvline(math.degrees(d.rom), color="C3", lw=0.8, label=f"range: {math.degrees(d.rom):.1f} deg")
        ax.set_title(f"{d.name}: {d.stiffness:.1f} N m/rad" if math.isfinite(d.stiffness) else d.name)
        ax.set_xlabel("platform angle (deg)")
        ax.set_ylabel("resisting torque (N m)")
        ax.legend(fontsize=7)
    fig.suptitle(f"Passive range of motion at {assessment.threshold:g} N m, and stiffness")
    files.append(save_figure(fig, out / "range_of_motion.png"))
    plt.close(fig)
    if assessment.spasticity:
        m = len(assessment.spasticity)
        fig, axes = plt.subplots(2, m, figsize=(4.2 * m, 6.4), squeeze=False)
        for col, s in enumerate(assessment.spasticity):
            ax = axes[0][col]
            speeds = np.degrees(s.speeds)
            caught = np.isfinite(s.catch_angles)
            ax.plot(speeds[caught], s.resistance[caught], "o", label="catch")
            ax.plot(speeds[~caught], s.resistance[~caught], "x", label="no catch")
            if s.found:
                v = np.linspace(math.degrees(s.speed_threshold), speeds.max(), 20)
                fit = s.damping * np.radians(v) + s.gain * (np.radians(v) - s.speed_threshold)
                ax.plot(v, fit, "-", lw=0.8, label=f"threshold {math.degrees(s.speed_threshold):.1f} deg/s")
            ax.set_title(f"stretching toward {s.name}")
            ax.set_xlabel("stretch speed (deg/s)")
            ax.set_ylabel("resistance beyond the slow ramp (N m)")
            ax.legend(fontsize=7)
            ax = axes[1][col]
            for (angles, excess), v in zip(s.curves, speeds, strict=True):
                ax.plot(np.degrees(angles), excess, lw=0.8, label=f"{v:.0f} deg/s")
            ax.set_xlabel("platform angle (deg)")
            ax.set_ylabel("resistance (N m)")
            ax.legend(fontsize=7)
        fig.suptitle("Spasticity: velocity-dependent resistance")
        fig.tight_layout()
        files.append(save_figure(fig, out / "spasticity.png"))
        plt.close(fig)
    return files
