"""The examples in the docstrings of the biped, multibody, viz and reports modules run and print what they say.

Each module's docstrings are collected with :mod:`doctest` from the imported module (so the examples see
the package as users import it) and run; a failing example fails its module's test, and a module with no
example at all fails too, so that an example cannot disappear unnoticed. Modules that need an optional
package (sympy for the derivation, Pinocchio for the oracle) are skipped with a reason when it is missing.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

MODULES = [
    "rehabkit.mechanisms.biped",
    "rehabkit.mechanisms.biped.model",
    "rehabkit.mechanisms.biped.kinematics",
    "rehabkit.mechanisms.biped.dynamics",
    "rehabkit.mechanisms.biped.anthropometry",
    "rehabkit.mechanisms.biped.simulation",
    "rehabkit.mechanisms.biped.drives",
    "rehabkit.mechanisms.biped.pinocchio_model",
    "rehabkit.mechanisms.biped.derive",
    "rehabkit.multibody",
    "rehabkit.multibody.engine",
    "rehabkit.multibody.ankle",
    "rehabkit.multibody.biped",
    "rehabkit.multibody.plants",
    "rehabkit.viz",
    "rehabkit.viz.biped",
    "rehabkit.viz.multibody",
    "rehabkit.viz.shoulder",
    "rehabkit.viz.singularity",
    "rehabkit.viz.therapy",
    "rehabkit.viz.progress",
    "rehabkit.viz.design",
    "rehabkit.viz.assessment",
    "rehabkit.reports",
    "rehabkit.reports.html",
    "rehabkit.reports.biped_run",
    "rehabkit.reports.ankle_session",
    "rehabkit.reports.progress",
    "rehabkit.reports.studies",
    "rehabkit.reports.assessment",
]

#: The optional packages a module's examples need (the module is skipped, with this reason, without them).
NEEDS = {
    "rehabkit.mechanisms.biped.derive": "sympy",
    "rehabkit.mechanisms.biped.pinocchio_model": "pinocchio",
}


@pytest.fixture
def in_tmp_path(tmp_path, monkeypatch):
    """Run in an empty folder, so that an example writing a relative path leaves nothing behind."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name: str, in_tmp_path) -> None:
    if name in NEEDS:
        pytest.importorskip(NEEDS[name], reason=f"the examples of {name} need {NEEDS[name]}")
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    tests = [t for t in finder.find(module, name) if t.examples]
    assert tests, f"{name} has no docstring examples"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    report: list[str] = []
    for test in sorted(tests, key=lambda t: t.name):
        runner.run(test, out=report.append)
    assert runner.tries > 0
    assert runner.failures == 0, f"{runner.failures} failing example(s) in {name}:\n{''.join(report)}"


def test_every_documented_module_is_listed() -> None:
    """A new public module of these packages has its examples run here too."""
    listed = set(MODULES)
    for package in ("rehabkit.mechanisms.biped", "rehabkit.multibody", "rehabkit.viz", "rehabkit.reports"):
        path = importlib.import_module(package).__path__
        for info in pkgutil.iter_modules(path):
            if not info.name.startswith("_"):
                assert f"{package}.{info.name}" in listed, f"{package}.{info.name} is not in MODULES"
