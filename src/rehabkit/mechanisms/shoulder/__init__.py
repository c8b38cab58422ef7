"""The spherical geared shoulder prosthesis (shoulder thesis, spec ``shoulder.md``).

A spherical 3R chain (axes a0, b1, d1 through the centre) carries the arm; three ground-mounted bevel gears drive
its joints through bevel planetary trains. Modules:

* :mod:`.geometry`: the thesis's data (a0, precision points, printed solutions), :class:`ShoulderGeometry`;
* :mod:`.kinematics`: positions, arm angles (psi, alpha), closed-form inverse kinematics (chapter 2);
* :mod:`.velocity`: velocity analysis and influence coefficients k1..k6 (§2.3);
* :mod:`.gears`: the gear trains (Willis relations, §2.4) and the cone angles (FOG1/FOG2, §4.4);
* :mod:`.statics`: virtual work, k7..k12, holding torques (chapter 4);
* :mod:`.analysis`: :func:`analyze`, everything at one configuration;
* :mod:`.synthesis`: kinematic synthesis by displacement matrices (§3.3), compiled multi-start solver;
* :mod:`.static_synthesis`: the static synthesis as printed (degenerate) and corrected (§4.4-4.5);
* :mod:`.scene`: points and arcs for drawing the mechanism.

Importing the package loads the compiled kinematic-synthesis solver (see
:func:`~rehabkit.mechanisms.shoulder.synthesis.warm_up`).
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
    E1,
    PRECISION_POINT_LABELS,
    PRECISION_POINTS,
    ShoulderGeometry,
    link_arcs,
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
from rehabkit.mechanisms.shoulder.static_synthesis import (
    StaticSolution,
    StaticSynthesisResult,
    synthesize_static,
    thesis_static_objective,
)
from rehabkit.mechanisms.shoulder.statics import LoadCase, holding_torques
from rehabkit.mechanisms.shoulder.synthesis import (
    KinematicSolution,
    KinematicSynthesisResult,
    SynthesisConvergenceError,
    kinematic_objective,
    refine_kinematic_solution,
    synthesize_kinematic,
)
from rehabkit.mechanisms.shoulder.velocity import influence_coefficients

__all__ = [
    "A0",
    "E1",
    "PRECISION_POINTS",
    "PRECISION_POINT_LABELS",
    "ShoulderGeometry",
    "link_arcs",
    "thesis_kinematic_solutions",
    "thesis_static_solutions",
    "chain_positions",
    "arm_direction",
    "arm_direction_from_angles",
    "arm_angles_from_direction",
    "solve_inverse_kinematics",
    "influence_coefficients",
    "GearRatios",
    "GearCones",
    "actuator_angles",
    "joint_angles_from_actuator_angles",
    "gear_train_angles",
    "willis_output_rate",
    "cone_angles_from_ratios",
    "gear_cones",
    "equal_cone_angle",
    "LoadCase",
    "holding_torques",
    "ShoulderAnalysis",
    "analyze",
    "analyze_arm_angles",
    "holding_torques_at_points",
    "KinematicSolution",
    "KinematicSynthesisResult",
    "SynthesisConvergenceError",
    "kinematic_objective",
    "refine_kinematic_solution",
    "synthesize_kinematic",
    "StaticSolution",
    "StaticSynthesisResult",
    "synthesize_static",
    "thesis_static_objective",
    "MechanismScene",
    "mechanism_scene",
    "scene_from_angles",
]
