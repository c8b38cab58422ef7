"""Writing recorded runs: CSV time series (atomically) and small HTML reports."""

from __future__ import annotations

import base64
import html
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["write_csv", "write_html_report", "atomic_write_text"]


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file, so a partial file never replaces a good one."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Columns of equal length to a CSV file with a header row (column names carry their units)."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    lines = [",".join(names)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in data]
    return atomic_write_text(path, "\n".join(lines) + "\n")


def write_html_report(path: str | Path, title: str, summary: dict, figures: list[Path], notes: list[str] = ()) -> Path:
    """A self-contained HTML page: a table of ``summary`` and the figures embedded as PNG data."""
    rows = "".join(
        f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fmt(v))}</td></tr>" for k, v in summary.items()
    )
    imgs = []
    for fig in figures:
        data = base64.b64encode(Path(fig).read_bytes()).decode("ascii")
        imgs.append(f'<figure><img alt="{html.escape(Path(fig).stem)}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{html.escape(Path(fig).stem.replace('_', ' '))}</figcaption></figure>")  # fmt: skip
    note_html = "".join(f"<p>{html.escape(n)}</p>" for n in notes)
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}
table{{border-collapse:collapse}}th,td{{border:1px solid #ccc;padding:4px 8px;text-align:left}}
img{{max-width:100%}}figure{{margin:1.5em 0}}</style></head>
<body><h1>{html.escape(title)}</h1>{note_html}<table>{rows}</table>{"".join(imgs)}</body></html>
"""
    return atomic_write_text(path, page)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)
