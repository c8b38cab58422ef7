"""Modules imported on first use, so that a command that never needs them starts without them.

``kernels = lazy_import("rehabkit.mechanisms.ankle._kinematics_kernels")`` at the top of a module
binds a module object at once; the module (and numba, which compiled kernels need) is imported the
first time one of its attributes is read. The dependency stays visible at the top of the file, and
``tests/test_imports.py`` reads these calls as imports.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from types import ModuleType

__all__ = ["lazy_import"]


def lazy_import(name: str) -> ModuleType:
    """The module ``name``, loaded on first attribute access (:class:`importlib.util.LazyLoader`).

    Parameters
    ----------
    name : str
        Absolute module name, e.g. ``"rehabkit.mechanisms.ankle._kinematics_kernels"``.

    Returns
    -------
    types.ModuleType
        The module itself if it is already imported, otherwise a lazily loading module.

    Raises
    ------
    ModuleNotFoundError
        If there is no module ``name``.

    Examples
    --------
    >>> from rehabkit.core.lazy import lazy_import
    >>> json = lazy_import("json")
    >>> json.dumps([1, 2])
    '[1, 2]'
    """
    if name in sys.modules:
        return sys.modules[name]
    parent, _, child = name.rpartition(".")
    if parent:
        importlib.import_module(parent)  # packages are cheap; only the leaf module waits
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        raise ModuleNotFoundError(f"no module named {name!r}", name=name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
