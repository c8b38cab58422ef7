"""Plots of a patient's progress across sessions: the range of motion reached and the tracking, per session; and
across the patient's assessments."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["progress_figures", "assessment_figure"]


def progress_figures(labels: Sequence[str], reached: Mapping[str, Sequence[float | None]],
                     limits: Mapping[str, float], rms_mm: Sequence[float | None],
                     stopped: Sequence[bool]) -> list:  # fmt: skip
    """Two matplotlib figures: the range of motion reached per session and direction (deg, with the patient's hard
    limits dashed), and the RMS tracking error per session (mm); a stopped session is marked in red.

    Parameters
    ----------
    labels : sequence of str
        One per session, in order (its number and date).
    reached : mapping of str to sequence
        Per anatomical direction, the angle reached in each session (deg; None: not moved that way).
    limits : mapping of str to float
        The patient's hard limit per direction (deg), where it has one.
    rms_mm : sequence
        The RMS actuator tracking error of each session (mm; None: unknown).
    stopped : sequence of bool
        Whether each session ended in a stop.

    Returns
    -------
    list of matplotlib.figure.Figure
        ``[range of motion, tracking]``; their ``get_label()`` is the file stem to save them under.

    Examples
    --------
    >>> figs = progress_figures(["1", "2"], {"plantarflexion": [10.0, 12.5], "inversion": [None, None]},
    ...                         {"plantarflexion": 20.0}, [0.02, 0.03], [False, True])
    >>> [f.get_label() for f in figs], [t.get_text() for t in figs[0].axes[0].get_legend().get_texts()]
    (['range_of_motion', 'tracking'], ['plantarflexion'])
    """
    from matplotlib.figure import Figure

    x = np.arange(len(labels))
    stopped = np.asarray(stopped, dtype=bool)
    rom = Figure(figsize=(9, 4.5), label="range_of_motion")
    ax = rom.add_subplot()
    for k, (name, values) in enumerate(reached.items()):
        y = np.array([np.nan if v is None else float(v) for v in values])
        if not np.isfinite(y).any():
            continue
        color = f"C{k}"
        ax.plot(x, y, "o-", color=color, label=name)
        if name in limits:
            ax.axhline(limits[name], color=color, linestyle="--", linewidth=1)
        if stopped.any():
            ax.plot(x[stopped], y[stopped], "x", color="red", markersize=9, markeredgewidth=2)
    ax.set_ylabel("range reached (deg)")
    ax.set_title("Range of motion reached per session (dashed: the patient's limits; red x: a stopped session)")
    _sessions_axis(ax, x, labels)
    if ax.lines:
        ax.legend(loc="best", fontsize=8)
    track = Figure(figsize=(9, 3.5), label="tracking")
    ax = track.add_subplot()
    y = np.array([np.nan if v is None else float(v) for v in rms_mm])
    ax.plot(x, y, "o-", color="C0")
    if stopped.any():
        ax.plot(x[stopped], y[stopped], "x", color="red", markersize=9, markeredgewidth=2)
    ax.set_ylabel("RMS tracking error (mm)")
    ax.set_title("How closely the robot followed the programme")
    _sessions_axis(ax, x, labels)
    for fig in (rom, track):
        fig.tight_layout()
    return [rom, track]


def _sessions_axis(ax, x, labels) -> None:
    step = max(1, len(labels) // 12)  # at most a dozen labels
    ax.set_xticks(x[::step], [labels[i] for i in range(0, len(labels), step)], rotation=30, fontsize=8)
    ax.set_xlabel("session")
    ax.grid(alpha=0.3)


def assessment_figure(progress: Mapping[str, Sequence]) -> object:
    """The assessments' passive range of motion and stiffness per direction across the assessments (two panels).

    Parameters
    ----------
    progress : mapping
        :func:`rehabkit.records.assessments.assessment_progress`'s.

    Returns
    -------
    matplotlib.figure.Figure
        Its ``get_label()`` is ``assessments``.

    Examples
    --------
    >>> fig = assessment_figure({"number": [1, 2], "date": ["2026-11-02", "2026-11-16"],
    ...                          "dorsiflexion range (deg)": [-10.0, -12.5],
    ...                          "dorsiflexion stiffness (N m/rad)": [30, 26]})
    >>> fig.get_label(), [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    ('assessments', ['dorsiflexion'])
    """
    from matplotlib.figure import Figure

    labels = [f"{n} ({d[5:]})" for n, d in zip(progress["number"], progress["date"], strict=True)]
    x = np.arange(len(labels))
    fig = Figure(figsize=(9, 6.5), label="assessments")
    rom, stiff = fig.subplots(2, 1, sharex=True)
    for key, values in progress.items():
        y = np.array([np.nan if v is None else float(v) for v in values], dtype=float) if key not in (
            "number", "date") else None  # fmt: skip
        if y is None or not np.isfinite(y).any():
            continue
        if key.endswith(" range (deg)"):
            rom.plot(x, y, "o-", label=key[: -len(" range (deg)")])
        elif key.endswith(" stiffness (N m/rad)"):
            stiff.plot(x, y, "s-", label=key[: -len(" stiffness (N m/rad)")])
    rom.set_ylabel("passive range of motion (deg)")
    stiff.set_ylabel("stiffness (N m/rad)")
    stiff.set_xticks(x, labels)
    stiff.set_xlabel("assessment")
    for ax in (rom, stiff):
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    rom.set_title("Assessments: range of motion and stiffness per direction")
    return fig
