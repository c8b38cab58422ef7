"""The examples in the docstrings of the documented public modules run and print what they say.

Every public module of the packages below (every ``.py`` file whose name does not start with an
underscore) is collected from the source tree, so a new module is tested without being listed here.
Each module's examples run with :mod:`doctest`; a failing example fails its module's test with the
doctest report. Nothing is skipped: a ``+SKIP`` directive is refused, and every public function and
class of a module's ``__all__`` must carry an example.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import io
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[1] / "src"

#: The packages whose public modules are documented with runnable examples, and single modules.
PACKAGES = (
    "rehabkit.core",
    "rehabkit.sim",
    "rehabkit.control",
    "rehabkit.actuators",
    "rehabkit.trajectories",
    "rehabkit.mechanisms.ankle",
    "rehabkit.patient",
    "rehabkit.devices",
    "rehabkit.records",
    "rehabkit.studies",
)
MODULES = ("rehabkit.errors", "rehabkit.io")

FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _public_modules() -> list[str]:
    names = list(MODULES)
    for package in PACKAGES:
        folder = SOURCE.joinpath(*package.split("."))
        names += [f"{package}.{p.stem}" for p in sorted(folder.glob("*.py")) if not p.stem.startswith("_")]
    return names


def _doctests(module) -> list[doctest.DocTest]:
    finder = doctest.DocTestFinder(exclude_empty=True)
    return [t for t in finder.find(module, module.__name__) if t.examples]


def test_the_module_list_is_complete():
    found = _public_modules()
    assert "rehabkit.mechanisms.ankle.kinematics" in found and "rehabkit.core.screws" in found
    assert not [n for n in found if n.rsplit(".", 1)[-1].startswith("_")]


@pytest.mark.parametrize("name", _public_modules())
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    tests = _doctests(module)
    skipped = [f"{t.name} line {t.lineno}" for t in tests for e in t.examples if e.options.get(doctest.SKIP)]
    assert not skipped, f"examples marked +SKIP in {name}: {skipped}"
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in tests:
        runner.run(test, out=out.write)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed:\n{out.getvalue()}"


def _public_objects(module) -> list[tuple[str, object]]:
    """Functions and classes defined in ``module`` and listed in its ``__all__``."""
    out = []
    for attr in getattr(module, "__all__", ()):
        obj = getattr(module, attr)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and getattr(obj, "__module__", None) == module.__name__:
            out.append((attr, obj))
    return out


@pytest.mark.parametrize("name", _public_modules())
def test_every_public_function_and_class_has_an_example(name):
    module = importlib.import_module(name)
    tested = {t.name[len(name) + 1 :].split(".")[0] for t in _doctests(module) if t.name != name}
    missing = [attr for attr, _ in _public_objects(module) if attr not in tested]
    assert not missing, f"{name}: public names without a docstring example: {missing}"
