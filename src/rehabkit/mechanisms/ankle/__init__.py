"""The 2-PUS+RR parallel ankle rehabilitation robot (ankle thesis, spec ``ankle.md``).

Modules: :mod:`.geometry` (parameters, modes, range of motion),
:mod:`.kinematics` (inverse kinematics, derivative route, real-time forward
kinematics), :mod:`.fk_polynomial` (all forward solutions by Sylvester
elimination), :mod:`.velocity` (screw theory), :mod:`.singularity`.
"""

from rehabkit.mechanisms.ankle.geometry import (
    BUILTIN_GEOMETRIES,
    AnkleGeometry,
    OperatingMode,
    RangeOfMotion,
    load_ankle,
)
from rehabkit.mechanisms.ankle.kinematics import (
    solve_forward_kinematics,
    solve_inverse_kinematics,
)

__all__ = [
    "BUILTIN_GEOMETRIES",
    "AnkleGeometry",
    "OperatingMode",
    "RangeOfMotion",
    "load_ankle",
    "solve_forward_kinematics",
    "solve_inverse_kinematics",
]
