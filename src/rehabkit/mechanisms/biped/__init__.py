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

Examples
--------
>>> import numpy as np
>>> from rehabkit.mechanisms.biped import JOINT_NAMES, joint_positions, load_biped
>>> model = load_biped()  # Table 4.2 of the thesis with the link lengths P-A
>>> JOINT_NAMES[:3]
('right hip', 'right knee', 'right ankle')
>>> joint_positions(model, np.zeros(6))[0, :, 2].round(4).tolist()  # heights of hip, knee, ankle, foot end (m)
[0.0, -0.2568, -0.4848, -0.5648]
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
