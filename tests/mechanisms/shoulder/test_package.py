"""The package's shape: an explicit ``__all__`` of numba-free names, and no work at import."""

import ast
import importlib
import re
import types
from pathlib import Path

import pytest

import rehabkit.mechanisms.shoulder as shoulder

from .probe import HEAVY, imports_of

#: The modules the package's names may come from: none of them needs compiled code.
LIGHT_MODULES = ("geometry", "kinematics", "velocity", "gears", "statics", "analysis", "scene")


def test_all_lists_exactly_the_imported_public_names():
    public = {n for n, v in vars(shoulder).items() if not n.startswith("_") and not isinstance(v, types.ModuleType)}
    assert set(shoulder.__all__) == public
    assert len(shoulder.__all__) == len(set(shoulder.__all__))
    for name in shoulder.__all__:
        value = getattr(shoulder, name)
        home = getattr(value, "__module__", None)
        if home is None:  # constants: found in one of the light modules
            assert any(getattr(importlib.import_module(f"{shoulder.__name__}.{m}"), name, None) is value
                       for m in LIGHT_MODULES), name  # fmt: skip
        else:
            assert home.rsplit(".", 1)[-1] in LIGHT_MODULES, (name, home)


def test_the_docstring_lists_every_module():
    for module in (*LIGHT_MODULES, "synthesis", "static_synthesis"):
        assert f":mod:`.{module}`" in shoulder.__doc__


def test_importing_the_package_loads_no_solver_and_no_kernel():
    probe = imports_of("import rehabkit.mechanisms.shoulder")
    assert probe.loaded_by_shoulder() == {}, probe.loaded_by_shoulder()
    assert not probe.loaded("scipy.optimize") and not probe.loaded("mujoco")
    for module in ("synthesis", "static_synthesis", "_synthesis_kernels", "_static_synthesis_kernels"):
        assert not probe.loaded(f"rehabkit.mechanisms.shoulder.{module}")


def test_importing_the_synthesis_modules_compiles_nothing():
    """The kernels, and numba with them, load on the first synthesis."""
    probe = imports_of("import rehabkit.mechanisms.shoulder.synthesis, rehabkit.mechanisms.shoulder.static_synthesis")
    assert "numba" not in probe.loaded_by_shoulder()
    assert not probe.loaded("rehabkit.mechanisms.shoulder._synthesis_kernels")
    probe = imports_of("from rehabkit.mechanisms.shoulder.synthesis import warm_up; warm_up()")
    assert probe.loaded("rehabkit.mechanisms.shoulder._synthesis_kernels") and probe.loaded("numba")


def test_only_the_private_kernel_modules_import_numba():
    folder = Path(shoulder.__file__).parent
    importing = set()
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(n == "numba" or n.startswith("numba.") for n in names):
                importing.add(path.name)
    assert importing == {"_synthesis_kernels.py", "_static_synthesis_kernels.py"}
    assert all(re.fullmatch(r"_[a-z_]+_kernels\.py", name) for name in importing)


def test_importing_the_package_does_not_load_numba():
    probe = imports_of("import rehabkit.mechanisms.shoulder")
    if probe.loaded("numba") and not probe.loaded_by_shoulder():
        pytest.skip(f"numba is imported by {probe.importers['numba']}, outside the shoulder package")
    for name in HEAVY:
        assert not probe.loaded(name), (name, probe.importers.get(name))
