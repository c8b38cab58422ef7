"""Saving a biped run: its time series (CSV), plots (PNG) and the stick-figure animation (GIF)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rehabkit.io import write_csv
from rehabkit.mechanisms.biped.simulation import JOINT_KEYS, BipedRun
from rehabkit.viz.biped import animate_biped, plot_biped_run

__all__ = ["save_biped_run", "biped_columns"]


def biped_columns(run: BipedRun) -> dict[str, np.ndarray]:
    """The run's record as CSV columns in human units (deg, deg/s, N m, V, A; the names carry them).

    Parameters
    ----------
    run : BipedRun
        A run of :func:`rehabkit.mechanisms.biped.simulation.simulate`.

    Returns
    -------
    dict of str to ndarray
        ``time_s``, then per joint (``right_hip`` .. ``left_ankle``) its reference and angle (deg),
        rate (deg/s), controller torque (N m), motor voltage (V) and current (A), each (n,).

    Examples
    --------
    >>> from rehabkit.mechanisms.biped.simulation import position_experiment
    >>> columns = biped_columns(position_experiment(duration=0.2))
    >>> len(columns), list(columns)[:4]
    (37, ['time_s', 'right_hip_ref_deg', 'right_hip_deg', 'right_hip_rate_deg_s'])
    """
    cols = {"time_s": run.time}
    deg = np.degrees
    signals = run.motor_signals()
    for k, name in enumerate(JOINT_KEYS):
        cols[f"{name}_ref_deg"] = deg(run.reference[:, k])
        cols[f"{name}_deg"] = deg(run.q[:, k])
        cols[f"{name}_rate_deg_s"] = deg(run.qd[:, k])
        cols[f"{name}_torque_Nm"] = run.torque[:, k]
        cols[f"{name}_motor_V"] = signals[k].voltage
        cols[f"{name}_motor_A"] = signals[k].current
    return cols


def save_biped_run(run: BipedRun, out: str | Path, animation: bool = True) -> dict[str, str]:
    """Time series (CSV), plots (PNG) and, with ``animation``, the stick-figure GIF of ``run`` into ``out``.

    Parameters
    ----------
    run : BipedRun
        A run of :func:`rehabkit.mechanisms.biped.simulation.simulate`.
    out : str or Path
        The folder (created if needed). Every file is written atomically.
    animation : bool, optional
        Also write ``<experiment>.gif`` (:func:`rehabkit.viz.biped.animate_biped`).

    Returns
    -------
    dict of str to str
        ``{"csv": path, <plot name>: path, ..., "animation": path}``.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.mechanisms.biped.simulation import position_experiment
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     files = save_biped_run(position_experiment(duration=0.2), folder, animation=False)
    >>> sorted(files)
    ['csv', 'errors', 'joint_angles', 'motors', 'sagittal_patterns', 'torques']
    """
    out = Path(out)
    files = {"csv": str(write_csv(out / "timeseries.csv", biped_columns(run)))}
    for p in plot_biped_run(run, out):
        files[p.stem] = str(p)
    if animation:
        files["animation"] = str(animate_biped(run, out / f"{run.experiment}.gif"))
    return files
