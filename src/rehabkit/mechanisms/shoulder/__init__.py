"""The spherical geared shoulder prosthesis (the shoulder thesis; its validation is ``docs/shoulder.md``).

A spherical 3R chain (axes a0, b1, d1 through the centre) carries the arm; three ground-mounted bevel gears drive
its joints through bevel planetary trains. Modules:

* :mod:`.geometry`: the thesis's data (a0, precision points, printed solutions), :class:`ShoulderGeometry` and
  :func:`load_shoulder` (a built-in geometry by name, or a TOML file);
* :mod:`.kinematics`: positions, arm angles (psi, alpha), closed-form inverse kinematics (thesis §2.2);
* :mod:`.velocity`: velocity analysis and influence coefficients k1..k6 (thesis §2.3);
* :mod:`.gears`: the gear trains (Willis relations, thesis §2.4) and the cone angles (FOG1/FOG2, thesis §4.4);
* :mod:`.statics`: virtual work, k7..k12, holding torques (thesis chapter 4);
* :mod:`.analysis`: :func:`analyze`, everything at one configuration;
* :mod:`.scene`: points and arcs for drawing the mechanism;
* :mod:`.synthesis`: kinematic synthesis by displacement matrices (thesis §3.3), compiled multi-start solver;
* :mod:`.static_synthesis`: the static synthesis as printed (degenerate) and corrected (thesis §4.4-4.5).

The names below come from the modules that need no compiled code; importing the package loads neither numba nor
scipy's optimisers. The two synthesis modules are imported by name, e.g.
``from rehabkit.mechanisms.shoulder.synthesis import synthesize_kinematic``; their compiled kernels
(``_synthesis_kernels``, ``_static_synthesis_kernels``) load the first time a synthesis runs.
"""

from rehabkit.mechanisms.shoulder.analysis import (
    ShoulderAnalysis,
    analyze,
    analyze_arm_angles,
    holding_torques_at_points,
)
from rehabkit.mechanisms.shoulder.gears import (
    GearCones,
    GearRatios,
    actuator_angles,
    cone_angles_from_ratios,
    equal_cone_angle,
    gear_cones,
    gear_train_angles,
    joint_angles_from_actuator_angles,
    willis_output_rate,
)
from rehabkit.mechanisms.shoulder.geometry import (
    A0,
    BUILTIN_GEOMETRIES,
    E1,
    PRECISION_POINT_LABELS,
    PRECISION_POINTS,
    ShoulderGeometry,
    link_arcs,
    load_shoulder,
    thesis_kinematic_solutions,
    thesis_static_solutions,
)
from rehabkit.mechanisms.shoulder.kinematics import (
    arm_angles_from_direction,
    arm_direction,
    arm_direction_from_angles,
    chain_positions,
    solve_inverse_kinematics,
)
from rehabkit.mechanisms.shoulder.scene import MechanismScene, mechanism_scene, scene_from_angles
from rehabkit.mechanisms.shoulder.statics import LoadCase, holding_torques
from rehabkit.mechanisms.shoulder.velocity import InfluenceCoefficients, influence_coefficients

__all__ = [
    # geometry
    "A0",
    "BUILTIN_GEOMETRIES",
    "E1",
    "PRECISION_POINTS",
    "PRECISION_POINT_LABELS",
    "ShoulderGeometry",
    "link_arcs",
    "load_shoulder",
    "thesis_kinematic_solutions",
    "thesis_static_solutions",
    # kinematics
    "arm_angles_from_direction",
    "arm_direction",
    "arm_direction_from_angles",
    "chain_positions",
    "solve_inverse_kinematics",
    # velocity
    "InfluenceCoefficients",
    "influence_coefficients",
    # gears
    "GearCones",
    "GearRatios",
    "actuator_angles",
    "cone_angles_from_ratios",
    "equal_cone_angle",
    "gear_cones",
    "gear_train_angles",
    "joint_angles_from_actuator_angles",
    "willis_output_rate",
    # statics
    "LoadCase",
    "holding_torques",
    # analysis
    "ShoulderAnalysis",
    "analyze",
    "analyze_arm_angles",
    "holding_torques_at_points",
    # scene
    "MechanismScene",
    "mechanism_scene",
    "scene_from_angles",
]
