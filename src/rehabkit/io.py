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

import numpy as np

__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_write_with", "write_csv", "save_figure", "file_mode"]


def file_mode() -> int:
    """The permission bits of a newly created regular file: ``0o666`` without the umask's bits."""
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
    """Write ``data`` to ``path`` atomically (see the module docstring)."""

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())

    return atomic_write_with(path, write)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> atomic_write_text(folder / "a.txt", "hello\\n").read_text()
    'hello\\n'
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray]) -> Path:
    """Columns of equal length to a CSV file with a header row (the names carry their units).

    Values are written with 9 significant digits (``%.9g``).
    """
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    lines = [",".join(names)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in data]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def save_figure(fig, path: str | Path, dpi: int = 130) -> Path:
    """Write the matplotlib figure ``fig`` to ``path`` atomically, in the format of its suffix."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format=fmt))
