"""Singularity maps of the ankle robot as PNG figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rehabkit.io import save_figure
from rehabkit.mechanisms.ankle.singularity import SingularityMap

__all__ = ["plot_singularity_maps"]

# Unicode rather than mathtext: laying out TeX-like labels took most of the figure's time
_GREEK = {"psi_x": "ψx", "psi_y": "ψy", "psi_z": "ψz"}


def plot_singularity_maps(maps: list[SingularityMap], path: str | Path) -> Path:
    """|det A| and |det B| over each map's grid, with unreachable poses grey and det A = 0 drawn.

    One row per map (for instance mode 1 and mode 2), the layout of Figs. 4.7
    and 4.8 of the ankle thesis. Colours are logarithmic; the det A = 0 curve
    (type 2 singularities) and the type 1 poses are drawn in red.

    Parameters
    ----------
    maps : list of SingularityMap
        From :func:`rehabkit.mechanisms.ankle.singularity.singularity_map`.
    path : str or Path
        The PNG to write.

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.singularity import singularity_map
    >>> geometry = load_ankle("prototype")
    >>> maps = [singularity_map(geometry, mode, points=15) for mode in (1, 2)]
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     name = plot_singularity_maps(maps, Path(folder) / "maps.png").name
    >>> name
    'maps.png'
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import FuncFormatter, NullFormatter

    fig, axes = plt.subplots(len(maps), 2, figsize=(11, 4.2 * len(maps)), squeeze=False)
    for row, smap in zip(axes, maps):
        x = np.degrees(smap.angles_1)
        y = np.degrees(smap.angles_2)
        n1, n2 = smap.axis_names
        for ax, values, title, unit in (
            (row[0], np.abs(smap.det_a) * 1e9, "|det A|", "mm³"),
            (row[1], np.abs(smap.det_b), "|det B|", ""),
        ):
            ax.set_facecolor("0.8")  # unreachable poses show the background
            shown = np.ma.masked_invalid(np.where(smap.reachable, values, np.nan))
            positive = shown[shown > 0]
            vmin = float(positive.min()) if positive.size else 1e-12
            vmax = float(shown.max()) if shown.count() else 1.0
            mesh = ax.pcolormesh(
                x,
                y,
                np.ma.masked_less_equal(shown, 0),
                shading="auto",
                cmap="viridis",
                norm=LogNorm(vmin=max(vmin, vmax * 1e-6), vmax=vmax),
            )
            # plain-text numbers (1e+03, 1.8e+06): mathtext labels cost more to lay out than the map to draw
            bar = fig.colorbar(mesh, ax=ax, label=f"{title} {unit}".strip())
            plain = FuncFormatter(lambda value, _: f"{value:.3g}")
            bar.ax.yaxis.set_major_formatter(plain)
            wide = mesh.norm.vmax > 30.0 * mesh.norm.vmin  # wider: the decades alone are labelled
            bar.ax.yaxis.set_minor_formatter(NullFormatter() if wide else plain)
            if title == "|det A|" and np.any(smap.reachable):
                signed = np.where(smap.reachable, smap.det_a, np.nan)
                if np.nanmin(signed) < 0 < np.nanmax(signed) or np.any(signed == 0):
                    ax.contour(x, y, signed, levels=[0.0], colors="red", linewidths=1.5)
                    ax.plot([], [], color="red", label="det A = 0 (type 2)")
                    ax.legend(loc="upper right", fontsize=8)
            if title == "|det B|" and np.any(smap.type1):
                yy, xx = np.nonzero(smap.type1)
                ax.scatter(x[xx], y[yy], s=6, c="red", label=f"|u_z| < {smap.type1_tolerance} (type 1)")
                ax.legend(loc="upper right", fontsize=8)
            ax.set_xlabel(f"{_GREEK[n1]} (deg)")
            ax.set_ylabel(f"{_GREEK[n2]} (deg)")
            ax.set_title(f"{smap.geometry.name}, mode {int(smap.mode)}: {title}")
        reach = 100.0 * float(np.mean(smap.reachable))
        row[0].text(
            0.01,
            0.01,
            f"reachable {reach:.1f} % (grey: unreachable)",
            transform=row[0].transAxes,
            fontsize=8,
            va="bottom",
        )
    fig.tight_layout()
    out = save_figure(fig, path)
    plt.close(fig)
    return out
