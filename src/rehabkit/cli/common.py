"""Helpers shared by the command groups: output in human units, one-line errors."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

__all__ = ["emit", "fail", "console", "finite_json", "table", "prepare_out"]

#: Tables go to stdout; piped into a file or another program they keep their full width (rich would
#: otherwise cut them at 80 columns).
console = Console(width=None if sys.stdout.isatty() else 200)


def finite_json(value: Any) -> Any:
    """Convert numpy values to JSON types, refusing NaN and infinities."""
    if isinstance(value, dict):
        return {str(k): finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return finite_json(value.tolist())
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"refusing to print a non-finite number ({v}) in the JSON output")
        return v
    return value


def emit(payload: dict, as_json: bool, render) -> None:
    """Print ``payload`` as one JSON object, or call ``render(payload)`` for a human view."""
    if as_json:
        sys.stdout.write(json.dumps(finite_json(payload)) + "\n")
    else:
        render(payload)


def prepare_out(out) -> None:
    """Make the ``--out`` folder now, so that an unusable one is refused before a long run."""
    if out is None:
        return
    from pathlib import Path

    from rehabkit.errors import InvalidParameterError

    try:
        Path(out).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidParameterError(f"--out {str(out)!r} cannot be created: {exc.strerror}") from None


def fail(message: str) -> None:
    """One line on stderr and exit status 2."""
    sys.stderr.write(f"error: {message}\n")
    raise typer.Exit(code=2)


def table(title: str, columns: list[str], rows: list[list[Any]]) -> None:
    t = Table(title=title)
    for c in columns:
        t.add_column(c, justify="right")
    for r in rows:
        t.add_row(*[f"{v:.4f}" if isinstance(v, float) else str(v) for v in r])
    console.print(t)
