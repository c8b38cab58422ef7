"""Which heavy libraries a piece of code imports, and which file asked for each: run in a fresh interpreter."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from dataclasses import dataclass

#: The libraries that a light import must not load: the compiler, the optimisers, the multibody engine.
HEAVY = ("numba", "scipy.optimize", "mujoco")

_PROBE = textwrap.dedent(
    """
    import json, sys, traceback

    _importers = {}

    class _Watch:
        # Records the file whose import statement first asks for a watched module; imports nothing itself.
        def find_spec(self, name, path=None, target=None):
            if name in %r and name not in _importers:
                frames = [f.filename for f in traceback.extract_stack()[:-1] if "importlib" not in f.filename]
                _importers[name] = frames[-1] if frames else "?"
            return None

    sys.meta_path.insert(0, _Watch())
    """
)

# A module bound by rehabkit.core.lazy.lazy_import sits in sys.modules unexecuted until first used: not loaded.
_REPORT = textwrap.dedent(
    """
    _loaded = sorted(n for n, m in list(sys.modules.items()) if type(m).__name__ != "_LazyModule")
    print("PROBE " + json.dumps({"modules": _loaded, "importers": _importers}))
    """
)


@dataclass(frozen=True)
class Imports:
    """What a fresh interpreter had loaded after running the code, and who asked for the heavy libraries."""

    modules: frozenset[str]
    importers: dict[str, str]
    stdout: str

    def loaded(self, name: str) -> bool:
        return name in self.modules

    def loaded_by_shoulder(self) -> dict[str, str]:
        """The heavy libraries that a file of the shoulder package or of its CLI module imported."""
        return {
            name: path
            for name, path in self.importers.items()
            if "/mechanisms/shoulder/" in path.replace("\\", "/") or path.replace("\\", "/").endswith("cli/shoulder.py")
        }


def imports_of(code: str, timeout: float = 120.0) -> Imports:
    """Run ``code`` with ``python -c`` in a fresh interpreter and report its imports."""
    source = _PROBE % (HEAVY,) + textwrap.dedent(code) + _REPORT
    proc = subprocess.run([sys.executable, "-c", source], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    report = json.loads(next(line for line in reversed(lines) if line.startswith("PROBE "))[len("PROBE ") :])
    out = "\n".join(line for line in lines if not line.startswith("PROBE "))
    return Imports(frozenset(report["modules"]), report["importers"], out)
