"""Writing files: atomically, with the user's permissions, in one place.

Every file rehabkit writes (CSV time series, TOML programmes, HTML reports, PNG figures, GIF
animations) goes through :func:`atomic_write_bytes` or :func:`atomic_write_text`: the content is
written to a temporary file in the target's folder, flushed, given the permissions a plain
``open(path, "w")`` would give (``0o666`` masked by the process's umask), and renamed over the
target. A reader sees the old file or the new one, never half of one; an interrupted write leaves
no partial file under the final name.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:  # only for the annotation: importing rehabkit.io does not import matplotlib
    from matplotlib.figure import Figure

__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_write_with", "write_csv", "save_figure", "file_mode"]


def file_mode() -> int:
    """The permission bits of a newly created regular file: ``0o666`` without the umask's bits.

    Returns
    -------
    int
        The mode :func:`atomic_write_with` gives the files it writes.

    Examples
    --------
    >>> import os
    >>> old = os.umask(0o022)
    >>> oct(file_mode())
    '0o644'
    >>> _ = os.umask(old)
    """
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_with(path: str | Path, write: Callable[[str], None]) -> Path:
    """Create ``path`` atomically by calling ``write(temporary_path)`` and renaming the result.

    Parameters
    ----------
    path : str or Path
        The file to create or replace. Its folder is created if needed.
    write : callable
        Writes the whole content to the temporary path it is given (e.g. ``fig.savefig``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        If the folder cannot be created or written; no file is left under ``path``'s name.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> tmp = tempfile.TemporaryDirectory()
    >>> folder = pathlib.Path(tmp.name)
    >>> atomic_write_with(folder / "b.txt", lambda tmp: pathlib.Path(tmp).write_text("ok")).read_text()
    'ok'
    >>> sorted(p.name for p in folder.iterdir())  # no temporary file is left behind
    ['b.txt']
    >>> tmp.cleanup()
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # the temporary name keeps the suffix: writers that pick a format from it (Pillow, matplotlib) still can
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, file_mode())
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see the module docstring), flushed to disk before the rename.

    Parameters
    ----------
    path : str or Path
        The file to create or replace; its folder is created if needed.
    data : bytes
        The whole content.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        If the folder cannot be created or written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> tmp = tempfile.TemporaryDirectory()
    >>> folder = pathlib.Path(tmp.name)
    >>> atomic_write_bytes(folder / "sub" / "a.bin", b"abc").read_bytes()
    b'abc'
    >>> tmp.cleanup()
    """

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())

    return atomic_write_with(path, write)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        The file to create or replace; its folder is created if needed.
    text : str
        The whole content.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        If the folder cannot be created or written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> tmp = tempfile.TemporaryDirectory()
    >>> folder = pathlib.Path(tmp.name)
    >>> atomic_write_text(folder / "a.txt", "hello\\n").read_text()
    'hello\\n'
    >>> tmp.cleanup()
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_csv(path: str | Path, columns: Mapping[str, ArrayLike]) -> Path:
    """Columns of equal length to a CSV file with a header row (the names carry their units), atomically.

    Values are written with 9 significant digits (``%.9g``).

    Parameters
    ----------
    path : str or Path
        The file to create or replace.
    columns : mapping of str to array_like
        Column name (with its unit, e.g. ``q1_m``) to values, all of one length; the header keeps
        the mapping's order.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        The columns differ in length.
    OSError
        If the file cannot be written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> tmp = tempfile.TemporaryDirectory()
    >>> folder = pathlib.Path(tmp.name)
    >>> print(write_csv(folder / "run.csv", {"time_s": [0.0, 0.001], "q1_m": [1 / 3, 0.5]}).read_text(), end="")
    time_s,q1_m
    0,0.333333333
    0.001,0.5
    >>> tmp.cleanup()
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    lines = [",".join(names)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in data]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def save_figure(fig: Figure, path: str | Path, dpi: int = 130) -> Path:
    """Write the matplotlib figure ``fig`` to ``path`` atomically, in the format of its suffix.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to save (``bbox_inches="tight"``).
    path : str or Path
        The file to create or replace; ``.png`` when it has no suffix.
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        If the file cannot be written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from matplotlib.figure import Figure
    >>> fig = Figure(figsize=(2, 1))
    >>> _ = fig.add_subplot().plot([0, 1], [0, 1])
    >>> tmp = tempfile.TemporaryDirectory()
    >>> save_figure(fig, pathlib.Path(tmp.name) / "line.png").read_bytes()[1:4]
    b'PNG'
    >>> tmp.cleanup()
    """
    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=fmt))
