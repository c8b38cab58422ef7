"""No function takes more than about eight positional arguments (nine at the most).

Options beyond that are keyword-only or grouped (a named tuple of parameters, a work tuple). Exempt:
the command-line commands, whose parameters are the command's options (typer passes them by name),
and the generated ``lumped_parameters``, whose twelve arguments are the thesis's raw parameters.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "rehabkit"
MOST = 9
EXEMPT = {("mechanisms/biped/_lumped_parameters.py", "lumped_parameters")}


def _is_command(node: ast.FunctionDef, path: Path) -> bool:
    """A typer command of the command line: decorated ``@app.command(...)`` or registered as one (demo, serve)."""
    if path.parts[-2] != "cli":
        return False
    decorated = any("command" in ast.unparse(d) for d in node.decorator_list)
    return decorated or node.name in ("demo", "serve")


def test_no_function_takes_more_than_nine_positional_arguments():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            names = [a.arg for a in node.args.posonlyargs + node.args.args]
            count = len(names) - (1 if names[:1] in (["self"], ["cls"]) else 0)
            if count > MOST and (rel, node.name) not in EXEMPT and not _is_command(node, path):
                offenders.append(f"{rel}:{node.lineno} {node.name} takes {count}")
    assert not offenders, "\n".join(offenders)
