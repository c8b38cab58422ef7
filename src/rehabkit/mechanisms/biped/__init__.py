"""The fixed-hip 6-DOF biped gait simulator (biped thesis; docs/biped.md).

Modules: :mod:`.model` (parameters, joint limits, TOML, :func:`load_biped`), :mod:`.kinematics`
(Denavit–Hartenberg forward kinematics), :mod:`.dynamics` (M, C, g, forward and inverse dynamics,
energies), :mod:`.derive` (the symbolic derivation that writes the generated ``_dynamics_kernels``
and ``_lumped_parameters``; needs sympy), :mod:`.anthropometry` (legs from a person, de Leva 1996),
:mod:`.simulation` (the closed loop's components and the experiments of chapter 5),
:mod:`.pinocchio_model` (the same chain in Pinocchio, the tests' oracle). Compiled kernels are in
the private ``_*_kernels`` modules. Importing the package loads no compiler and does no work.

Joint order everywhere: ``[right hip, right knee, right ankle, left hip, left knee, left ankle]``,
rad; ``q = 0`` is both legs hanging straight down.
"""

from rehabkit.mechanisms.biped.kinematics import joint_positions, leg_frames
from rehabkit.mechanisms.biped.model import (
    BUILTIN_MODELS,
    JOINT_NAMES,
    BipedModel,
    JointLimits,
    Leg,
    Segment,
    check_joint_angles,
    load_biped,
)

__all__ = [
    "BUILTIN_MODELS",
    "JOINT_NAMES",
    "BipedModel",
    "JointLimits",
    "Leg",
    "Segment",
    "check_joint_angles",
    "load_biped",
    "joint_positions",
    "leg_frames",
]
