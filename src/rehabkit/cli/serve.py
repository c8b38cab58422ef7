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
) -> None:
    """Start the rehabkit console (FastAPI + uvicorn) and serve it at http://HOST:PORT."""
    import uvicorn

    from rehabkit.app.server import create_app

    typer.echo(f"rehabkit console at http://{host}:{port}  (job files in {results.resolve()}; Ctrl+C stops)")
    uvicorn.run(create_app(results, workers=workers), host=host, port=port, log_level="warning")
