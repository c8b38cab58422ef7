"""The 2-PUS+RR parallel ankle rehabilitation robot (ankle thesis; docs/ankle-kinematics.md, docs/therapy.md).

Modules: :mod:`.geometry` (parameters, operating modes, range of motion, :func:`load_ankle`),
:mod:`.kinematics` (inverse kinematics, the derivative route, real-time forward kinematics),
:mod:`.fk_polynomial` (every forward solution by Sylvester elimination), :mod:`.velocity` (screw
theory), :mod:`.singularity`, :mod:`.statics`, :mod:`.dynamics`, :mod:`.sizing` (actuators against
the datasheet), :mod:`.plant`, :mod:`.closed_loop` and :mod:`.signals` (the closed loop's
components and its record's columns), :mod:`.session` (a therapy session: checks, run).
Compiled kernels are in the private ``_*_kernels`` modules. Importing the package loads no
compiler and does no work.
"""

from rehabkit.mechanisms.ankle.geometry import (
    BUILTIN_GEOMETRIES,
    AnkleGeometry,
    OperatingMode,
    RangeOfMotion,
    load_ankle,
)
from rehabkit.mechanisms.ankle.kinematics import solve_forward_kinematics, solve_inverse_kinematics

__all__ = [
    "BUILTIN_GEOMETRIES",
    "AnkleGeometry",
    "OperatingMode",
    "RangeOfMotion",
    "load_ankle",
    "solve_forward_kinematics",
    "solve_inverse_kinematics",
]
