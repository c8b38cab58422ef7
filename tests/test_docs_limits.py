"""``docs/limits.md`` lists every physical bound the library checks, as the code defines it.

The table is generated from the bound constants themselves (:class:`rehabkit.core.bounds.Bound` objects that the
modules publish in ``__all__``), so the page cannot drift from the code, and a new bound that is not on the page
fails here. Regenerate the page's table with ``python tests/test_docs_limits.py``.
"""

from __future__ import annotations

import importlib
import math
import pkgutil
import sys
from pathlib import Path

import rehabkit
from rehabkit.core.bounds import Bound

PAGE = Path(__file__).resolve().parents[1] / "docs" / "limits.md"
BEGIN, END = "<!-- bounds:begin -->", "<!-- bounds:end -->"

#: Modules not scanned: the console and the command line only read the library's bounds.
SKIP = ("rehabkit.app", "rehabkit.cli")


def _number(v: float, unit: str) -> str:
    if unit == "rad" and v != 0 and math.isfinite(v):
        return f"{v:.6g} ({math.degrees(v):.6g} deg)"
    return f"{v:.6g}"


def published_bounds() -> list[tuple[str, str, Bound]]:
    """(module, name, bound) of every Bound a module publishes in ``__all__``, alone or in a dict."""
    found = []
    for info in pkgutil.walk_packages(rehabkit.__path__, "rehabkit."):
        if info.name.startswith(SKIP) or info.name.rsplit(".", 1)[-1].startswith("_"):
            continue
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            value = getattr(module, name, None)
            if getattr(value, "__module__", info.name) != info.name and not isinstance(value, (Bound, dict)):
                continue
            if isinstance(value, Bound):
                found.append((info.name, name, value))
            elif isinstance(value, dict) and value and all(isinstance(v, Bound) for v in value.values()):
                found.extend((info.name, f"{name}[{k!r}]", v) for k, v in value.items())
    unique = {}
    for module, name, bound in found:  # a constant re-exported by a package is listed once, where it is defined
        unique.setdefault((name, bound), (module, name, bound))
    return sorted(unique.values(), key=lambda row: (row[0], row[1]))


def table() -> str:
    rows = ["| constant | quantity | interval | unit |", "|---|---|---|---|"]
    for module, name, b in published_bounds():
        interval = (f"{'(' if b.open_lower else '['}{_number(b.lower, b.unit)}, "
                    f"{_number(b.upper, b.unit)}{')' if b.open_upper else ']'}")  # fmt: skip
        rows.append(f"| `{module}.{name}` | {b.name} | {interval} | {b.unit or '-'} |")
    return "\n".join(rows)


def _block(text: str) -> str:
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip()


def test_the_limits_page_lists_every_bound_as_the_code_defines_it():
    assert BEGIN in PAGE.read_text() and END in PAGE.read_text()
    assert _block(PAGE.read_text()) == table(), "docs/limits.md is out of date: run python tests/test_docs_limits.py"


def test_every_parameter_kind_publishes_bounds():
    modules = {module for module, _, _ in published_bounds()}
    for expected in ("rehabkit.mechanisms.ankle.geometry", "rehabkit.mechanisms.ankle.statics",
                     "rehabkit.mechanisms.ankle.closed_loop", "rehabkit.mechanisms.biped.model",
                     "rehabkit.mechanisms.biped.simulation", "rehabkit.trajectories.therapy",
                     "rehabkit.actuators.dc_motor", "rehabkit.sim.safety"):  # fmt: skip
        assert expected in modules, f"{expected} publishes no Bound"


if __name__ == "__main__":
    text = PAGE.read_text()
    PAGE.write_text(text.split(BEGIN, 1)[0] + BEGIN + "\n" + table() + "\n" + END + text.split(END, 1)[1])
    print(f"wrote {PAGE}", file=sys.stderr)
