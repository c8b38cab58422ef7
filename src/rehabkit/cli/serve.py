"""``rehabkit serve``: the browser console."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def serve(
    host: Annotated[str, typer.Option(help="Address to listen on (127.0.0.1: this machine only).")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="TCP port.", min=1, max=65535)] = 8000,
    results: Annotated[Path, typer.Option(help="Folder for the jobs' files.")] = Path("rehabkit-console"),
    workers: Annotated[int, typer.Option(help="Jobs run at the same time.", min=1, max=16)] = 2,
    max_computing: Annotated[
        int | None,
        typer.Option(help="Expensive requests computing at once, more get 429 (default: --workers).", min=1, max=64),
    ] = None,
    keep_days: Annotated[
        float | None,
        typer.Option(
            help="Remove job folders older than this many days (default 7, or $REHABKIT_KEEP_DAYS).",
            min=1e-6,
            max=36500,
        ),
    ] = None,  # fmt: skip
    max_results_mb: Annotated[
        float | None,
        typer.Option(
            help="Remove the oldest job folders beyond this total, MiB (default 1024, or $REHABKIT_MAX_RESULTS_MB).",
            min=0,
            max=1e7,
        ),
    ] = None,  # fmt: skip
) -> None:
    """Start the rehabkit console (FastAPI + uvicorn) and serve it at http://HOST:PORT."""
    import uvicorn

    from rehabkit.app.server import create_app

    app = create_app(results, workers=workers, max_computing=max_computing, keep_days=keep_days,
                     max_results_mb=max_results_mb)  # fmt: skip
    typer.echo(f"rehabkit console at http://{host}:{port}  (job files in {results.resolve()}; Ctrl+C stops)")
    uvicorn.run(app, host=host, port=port, log_level="warning")
