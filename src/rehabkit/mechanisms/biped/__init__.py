"""The fixed-hip 6-DOF biped gait simulator (biped thesis, spec ``biped.md``).

Modules: :mod:`.model` (parameters, joint limits, TOML), :mod:`.kinematics`
(Denavit–Hartenberg forward kinematics), :mod:`.dynamics` (M, C, g, forward
and inverse dynamics, energies), :mod:`.derive` (the symbolic derivation that
writes :mod:`._generated`; needs sympy), :mod:`.printed` (the thesis's printed
matrices, typos included, for comparison), :mod:`.pinocchio_model` (the same
chain in Pinocchio, the tests' oracle).

Joint order everywhere: ``[right hip, right knee, right ankle, left hip, left
knee, left ankle]``, rad; ``q = 0`` is both legs hanging straight down.

The names below are imported on first use, so that
``python -m rehabkit.mechanisms.biped.derive`` runs even when
``_generated.py`` is missing or broken.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "dynamics": (
        "VARIANTS",
        "coriolis_matrix",
        "coriolis_vector",
        "dynamics_terms",
        "forward_dynamics",
        "gravity_vector",
        "inverse_dynamics",
        "kinetic_energy",
        "mass_matrix",
        "mechanical_energy",
        "potential_energy",
        "state_derivative",
    ),
    "kinematics": ("com_positions", "dh_transform", "joint_positions", "leg_frames", "sagittal_points"),
    "model": (
        "BUILTIN_MODELS",
        "JOINT_NAMES",
        "BipedModel",
        "JointLimits",
        "Leg",
        "Segment",
        "check_joint_angles",
        "load_biped",
    ),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
