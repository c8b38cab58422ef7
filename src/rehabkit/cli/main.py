"""Entry point of the ``rehabkit`` command."""

from __future__ import annotations

import sys

import typer
from typer.exceptions import Abort, Exit, TyperException

from rehabkit import __version__
from rehabkit.cli.ankle import app as ankle_app
from rehabkit.cli.biped import app as biped_app
from rehabkit.cli.demo import demo
from rehabkit.cli.serve import serve
from rehabkit.cli.shoulder import app as shoulder_app
from rehabkit.errors import ConvergenceError, RehabkitError

app = typer.Typer(
    help="rehabkit: analyse, synthesise, control and simulate rehabilitation robots.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
app.add_typer(ankle_app, name="ankle")
app.add_typer(biped_app, name="biped")
app.add_typer(shoulder_app, name="shoulder")
app.command()(demo)
app.command()(serve)


@app.command()
def version() -> None:
    """Print the rehabkit version."""
    typer.echo(__version__)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; every error becomes one line on stderr and exit status 2."""
    try:
        rv = app(args=argv, standalone_mode=False)
    except Exit as exc:
        return int(exc.exit_code or 0)
    except Abort:
        sys.stderr.write("error: aborted\n")
        return 2
    except TyperException as exc:  # usage errors: bad option, bad value
        sys.stderr.write(f"error: {exc.format_message()}\n")
        return 2
    except ConvergenceError as exc:  # a solver that did not converge: not a usage error, and never a result
        sys.stderr.write(f"error: {exc}\n")
        return 1
    except RehabkitError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except (ValueError, OSError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
