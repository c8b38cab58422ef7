"""Plots of a closed-loop run of the ankle robot."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rehabkit.io import save_figure

__all__ = ["plot_closed_loop"]


def plot_closed_loop(result, out_dir: str | Path) -> list[Path]:
    """Actuator tracking, platform angles, voltages and loads as four PNG files in ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    t = result.time
    paths = []
    stop = result.stop_time

    def mark_stop(ax):
        if stop is not None:
            ax.axvline(stop, color="red", linestyle="--", linewidth=1, label=f"stop: {result.stop_reason.label}")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, result.reference[:, j] * 1e3, "k--", linewidth=1, label="reference q*")
        ax.plot(t, result.measured[:, j] * 1e3, label="encoder")
        ax.set_ylabel(f"q{j + 1} (mm)")
        err = (result.measured[:, j] - result.reference[:, j]) * 1e3
        twin = ax.twinx()
        twin.plot(t, err, color="tab:red", alpha=0.4, linewidth=0.8)
        twin.set_ylabel("error (mm)", color="tab:red")
        mark_stop(ax)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Actuator tracking")
    paths.append(save_figure(fig, out / "actuator_tracking.png"))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4))
    names = ("psi_x", "psi_y", "psi_z")
    for k in range(3):
        if np.any(result.reference[:, 6 + k] != 0) or np.any(result.platform_angles[:, k] != 0):
            ax.plot(t, np.degrees(result.reference[:, 6 + k]), "--", linewidth=1, label=f"{names[k]} desired")
            ax.plot(t, np.degrees(result.estimated_angles[:, k]), label=f"{names[k]} from encoders (FK)")
    mark_stop(ax)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (deg)")
    ax.legend(fontsize=8)
    ax.set_title("Platform angles")
    paths.append(save_figure(fig, out / "platform_angles.png"))
    plt.close(fig)

    for values, label, ylabel, title, name in (
        (result.voltage, "u{}", "voltage (V)", "Motor voltages", "voltages.png"),
        (result.loads, "load on carriage {}", "force (N)",
         "Carriage loads from the mechanism (passive torque, platform weight)", "forces.png"),
    ):  # fmt: skip
        fig, ax = plt.subplots(figsize=(9, 3.5))
        for j in range(2):
            ax.plot(t, values[:, j], linewidth=0.8, label=label.format(j + 1))
        mark_stop(ax)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        ax.set_title(title)
        paths.append(save_figure(fig, out / name))
        plt.close(fig)
    return paths
