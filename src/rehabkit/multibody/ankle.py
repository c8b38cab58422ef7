"""The 2-PUS+RR ankle robot as a MuJoCo model, generated from its geometry, masses and actuator.

Bodies (world frame of the ankle thesis: Y up along the post, gravity along -Y):

* the **platform** hangs on the RR joint at O: a hinge about Y (psi_y), then a
  hinge about X (psi_x, mode 1) or Z (psi_z, mode 2), in the order of the
  rotation R = R_y R_x or R_y R_z the kinematics uses. Mode 2 as built
  (``lock_psi_y``, ankle thesis §5.4; docs/deviations.md, D21) has no psi_y hinge;
* each **carriage** slides along Z on its guide at (x_A, -c): a slide joint
  whose position is the actuator coordinate q_i, driven by a motor actuator;
* each **rod** hangs on its carriage by a universal joint (two hinges
  perpendicular to the rod) and meets the platform point B_i at a spherical
  joint, closed by a ``connect`` equality constraint.

The actuator model (6.8) of the ankle thesis, ``J_eq q'' = -alpha q' + beta u - p xi``, divided
by p, is ``(J_m/p^2 + m) q'' = -(alpha/p) q' + (beta/p) u - xi``: the carriage
mass m is the body's, the rotor's reflected inertia J_m/p^2 is the slide
joint's ``armature``, alpha/p its ``damping`` (back-emf and friction), and the
actuator's gear is beta/p (N per volt), with the supply's +-12 V as control
range. Masses and inertias are the documented estimates of
:data:`rehabkit.mechanisms.ankle.statics.PROTOTYPE_MASSES` (the carriage mass
of Table 6.1 of the ankle thesis, the parts' weights on its drawings, Annex A).

Loads: gravity on every body; the passive ankle torque M_P(psi_x) about X on
the platform (applied each step by the plant); the leg load F_P = 157 N along
-Y acts through the fixed point O, so it has no generalized force on any
joint and only loads the post: it is not applied (it changes no motion and no
actuator force).

Constraint settings (why they are not MuJoCo's defaults): the default
``solref`` (0.02 s, damping ratio 1) lets each closed loop sag by millimetres
under the leg's torque. The loops are made stiff: ``solimp`` at MuJoCo's
largest impedance (0.9999) and ``solref`` at the deadbeat limit of the step
(time constant 2 dt, ratio 1), with the Euler integrator (implicit in the joint
damping). What remains is the constraint's regularisation, (1 - d)/d times its
inverse effective mass, which is large at the tip of a 5-g rod: at a 1-ms step
the loops close to 7e-6 m under the flexion loads (about 100 N per rod). The
error scales with the time constant squared, so the model steps at 0.25 ms
(four steps per 1-ms control period, the command held): about 4e-7 m, tested
over a 60-s session (docs/multibody.md, "Loop-closure settings").

Examples
--------
>>> import numpy as np
>>> from rehabkit.mechanisms.ankle import load_ankle
>>> from rehabkit.multibody.ankle import build_ankle, set_ankle_pose
>>> mm = build_ankle(load_ankle("prototype"), mode=1)
>>> set_ankle_pose(mm, np.radians([20.0, 10.0, 0.0]))
>>> sites = mm.info["sites"]
>>> bool(np.allclose(mm.data.site_xpos[sites["B1"]], mm.data.site_xpos[sites["rod_end1"]]))  # loop closed
True
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.actuators.hbridge import VNH2SP30, HBridge
from rehabkit.core.lazy import lazy_import
from rehabkit.errors import InvalidParameterError
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, KinematicParams, OperatingMode, check_mode, check_pose
from rehabkit.mechanisms.ankle.kinematics import platform_points, slider_motion, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.plant import DriveParams, PlantStart, analytic_start, make_drive, platform_motion
from rehabkit.mechanisms.ankle.platform_imu import imu_mount
from rehabkit.mechanisms.ankle.signals import PLATFORM_SIZE, Platform
from rehabkit.mechanisms.ankle.statics import GRAVITY, PASSIVE_TORQUE_COEFFICIENTS, PROTOTYPE_MASSES, AnkleMassModel
from rehabkit.multibody.engine import (
    MujocoModel,
    check_timestep,
    load_mujoco,
    mj_step_address,
    mjcf_header,
    substeps_per_period,
)
from rehabkit.patient.model import PatientParams, no_patient_params
from rehabkit.sim.loop import Component, PlantBuild

_kernels = lazy_import("rehabkit.multibody._ankle_kernels")
_imu_kernels = lazy_import("rehabkit.sensors._imu_kernels")

__all__ = [
    "ankle_mjcf",
    "build_ankle",
    "set_ankle_pose",
    "rod_frames",
    "TIMESTEP",
    "SOLIMP",
    "MujocoAnkleIndex",
    "MujocoAnkleParams",
    "MujocoAnkleWork",
    "mujoco_plant_component",
    "MujocoPlant",
]

#: MuJoCo's step (s): four per 1-ms control period (see the module docstring).
TIMESTEP = 2.5e-4
#: The largest impedance MuJoCo allows (mjMAXIMP); the time constant of ``solref`` is 2 timesteps.
SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)


#: A three-quarter view with Y (the post) up: from the front right, slightly above.
_CAMERA_POS = np.array([0.42, 0.16, 0.40])
_CAMERA_TARGET = np.array([0.0, -0.03, 0.06])


def _camera_axes() -> np.ndarray:
    """The camera's image x and y axes (MuJoCo ``xyaxes``), with the world's Y up in the picture."""
    forward = _CAMERA_TARGET - _CAMERA_POS
    x = np.cross(forward, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, forward)
    return np.concatenate([x, y / np.linalg.norm(y)])


def _vec(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def rod_frames(geometry: AnkleGeometry, mode: OperatingMode | int) -> tuple[np.ndarray, np.ndarray]:
    """Home rod directions ``d0`` (2, 3) and universal-joint axes ``(e1, e2)`` (2, 2, 3), (e1, e2, d0) right-handed.

    ``d0`` is the unit vector from each carriage's guide point to its platform
    point at the home pose (inverse kinematics at zero angles); ``e1`` is
    horizontal (perpendicular to the guide Z and the rod).

    Parameters
    ----------
    geometry : AnkleGeometry
        The robot.
    mode : OperatingMode or int
        1 or 2.

    Returns
    -------
    d0 : ndarray, shape (2, 3)
        Home rod directions.
    axes : ndarray, shape (2, 2, 3)
        ``(e1, e2)`` per rod: the universal joint's two hinge axes.

    Raises
    ------
    InvalidParameterError
        An unknown mode, or mode 2 on an asymmetric platform.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> d0, axes = rod_frames(load_ankle("prototype"), 1)
    >>> d0.round(4)  # the home rod unit vectors
    array([[ 0.2732,  0.4876,  0.8292],
           [-0.2732,  0.4876,  0.8292]])
    >>> bool(np.allclose(np.cross(axes[:, 0], axes[:, 1]), d0))
    True
    """
    m = check_mode(geometry, mode)
    q = solve_inverse_kinematics(geometry, m, np.zeros(3))
    d0 = (geometry.home_points - geometry.guide_points(q)) / geometry.rod_lengths[:, None]
    axes = np.zeros((2, 2, 3))
    for i in range(2):
        e1 = np.cross([0.0, 0.0, 1.0], d0[i])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(d0[i], e1)
        axes[i] = (e1, e2)
    return d0, axes


def ankle_mjcf(
    geometry: AnkleGeometry,
    mode: OperatingMode | int = 1,
    masses: AnkleMassModel = PROTOTYPE_MASSES,
    actuator: ScrewActuator | None = None,
    *,
    lock_psi_y: bool | None = None,
    timestep: float = TIMESTEP,
    solref: tuple[float, float] | None = None,
    solimp: tuple[float, ...] = SOLIMP,
    include_motor: bool = True,
    imu_point: ArrayLike | None = None,
) -> str:
    """The MJCF text of the ankle robot (see the module docstring).

    Parameters
    ----------
    geometry : AnkleGeometry
        Dimensions: guides, rods, platform points.
    mode : OperatingMode or int, optional
        1 (flexion/extension and abduction/adduction) or 2 (inversion/eversion).
    masses : AnkleMassModel, optional
        Carriage, rod and platform masses and inertias (default :data:`PROTOTYPE_MASSES`).
    actuator : ScrewActuator, optional
        Motor and lead screw (default ``ScrewActuator()``).
    lock_psi_y : bool, optional
        Leave out the psi_y hinge; default True in mode 2 (the robot as built), False in mode 1.
    timestep : float, optional
        MuJoCo's step (s), default :data:`TIMESTEP`.
    solref : tuple of float, optional
        The loop closures' ``solref``; default ``(2 timestep, 1)``, the deadbeat limit.
    solimp : tuple of float, optional
        Their ``solimp``, default :data:`SOLIMP`.
    include_motor : bool, optional
        False leaves the motor's reflected inertia and damping out of the
        slider joints (the mechanism alone, as the Newton-Euler inverse
        dynamics sees it).
    imu_point : array_like, shape (3,), optional
        Where the platform IMU's site is, in the platform's frame (m); by default
        :func:`~rehabkit.mechanisms.ankle.platform_imu.imu_mount`. Its gyro and accelerometer sensors give
        the loop's IMU the platform's motion there.

    Returns
    -------
    str

    Raises
    ------
    InvalidParameterError
        An unknown mode, mode 2 on an asymmetric platform, ``lock_psi_y`` in
        mode 1, or a timestep out of range.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> xml = ankle_mjcf(load_ankle("prototype"), 2)
    >>> xml.splitlines()[0], 'name="psi_y"' in xml
    ('<mujoco model="ankle-2PUS-RR-prototype-mode2-locked">', False)
    """
    timestep = check_timestep(timestep)
    solref = (2.0 * timestep, 1.0) if solref is None else solref
    m = check_mode(geometry, mode)
    lock = (m is OperatingMode.MODE_2) if lock_psi_y is None else bool(lock_psi_y)
    if lock and m is not OperatingMode.MODE_2:
        raise InvalidParameterError("the psi_y lock belongs to mode 2 (the built robot's inversion/eversion mode)")
    act = ScrewActuator() if actuator is None else actuator
    p = act.p
    d0, axes = rod_frames(geometry, m)
    i5 = np.asarray(masses.platform_inertia, dtype=float)
    second = "psi_x" if m is OperatingMode.MODE_1 else "psi_z"
    second_axis = (1, 0, 0) if m is OperatingMode.MODE_1 else (0, 0, 1)
    invisible = 'contype="0" conaffinity="0"'
    platform = f"""
        <body name="platform">
          <joint name="{second}" type="hinge" axis="{_vec(second_axis)}"/>
          <inertial pos="{_vec(masses.platform_cog)}" mass="{masses.platform_mass:.17g}"
                    fullinertia="{_vec([i5[0, 0], i5[1, 1], i5[2, 2], i5[0, 1], i5[0, 2], i5[1, 2]])}"/>
          <geom type="box" pos="0 0.006 {0.55 * geometry.home_points[0, 2]:.6g}"
                size="{abs(geometry.home_points[0, 0]) * 1.15:.6g} 0.004 {0.6 * geometry.home_points[0, 2]:.6g}"
                rgba="0.3 0.5 0.8 0.9" {invisible}/>
          <geom type="capsule" fromto="0 0 0 0 0 {geometry.home_points[0, 2]:.6g}" size="0.006" {invisible}/>
          <site name="B1" pos="{_vec(geometry.home_points[0])}" size="0.006"/>
          <site name="B2" pos="{_vec(geometry.home_points[1])}" size="0.006"/>
          <site name="imu" pos="{_vec(imu_mount(geometry) if imu_point is None else imu_point)}" size="0.005"/>
        </body>"""
    if lock:
        rr = platform
    else:
        rr = f"""
      <body name="rr_yaw">
        <joint name="psi_y" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>{platform}
      </body>"""
    electrical = act.armature_inductance > 0.0
    if not include_motor:
        armature, damping = 0.0, 0.0
    elif electrical:  # the back-EMF acts through the current the plant integrates
        armature, damping = act.rotor_inertia / p**2, act.motor_friction / p**2 + act.guide_friction
    else:
        armature, damping = act.rotor_inertia / p**2, act.alpha / p
    if electrical:  # the control is the armature current (A): force k_m i / p
        motors = [
            f'''
    <motor name="motor{i}" joint="slider{i}" gear="{act.torque_constant / p:.17g}" ctrllimited="false"/>'''
            for i in (1, 2)
        ]
    else:  # the control is the voltage: (6.8) with L_a = 0, force beta u / p
        motors = [
            f'''
    <motor name="motor{i}" joint="slider{i}" gear="{act.beta / p:.17g}" ctrllimited="true"
           ctrlrange="{-act.voltage_limit:g} {act.voltage_limit:g}"/>'''
            for i in (1, 2)
        ]
    legs = []
    for i in range(2):
        rod_l = geometry.rod_lengths[i]
        d = d0[i]
        cog = d * rod_l * masses.rod_cog_fraction
        it = masses.rod_transverse_inertia * (np.eye(3) - np.outer(d, d)) + 1e-9 * np.outer(d, d)
        legs.append(f"""
    <body name="carriage{i + 1}" pos="{geometry.guide_x[i]:.17g} {-geometry.c:.17g} 0">
      <joint name="slider{i + 1}" type="slide" axis="0 0 1" armature="{armature:.17g}" damping="{damping:.17g}"/>
      <inertial pos="0 0 0" mass="{act.carriage_mass:.17g}" diaginertia="1e-5 1e-5 1e-5"/>
      <geom type="box" size="0.015 0.015 0.02" rgba="0.6 0.6 0.6 1" {invisible}/>
      <body name="rod{i + 1}">
        <joint name="u{i + 1}a" type="hinge" axis="{_vec(axes[i, 0])}"/>
        <joint name="u{i + 1}b" type="hinge" axis="{_vec(axes[i, 1])}"/>
        <inertial pos="{_vec(cog)}" mass="{max(masses.rod_mass, 1e-6):.17g}"
                  fullinertia="{_vec([it[0, 0], it[1, 1], it[2, 2], it[0, 1], it[0, 2], it[1, 2]])}"/>
        <geom type="capsule" fromto="0 0 0 {_vec(d * rod_l)}" size="0.004" rgba="0.8 0.4 0.2 1" {invisible}/>
        <site name="rod_end{i + 1}" pos="{_vec(d * rod_l)}" size="0.004"/>
      </body>
    </body>""")
    sr, si = _vec(solref), _vec(solimp)
    name = f"ankle-2PUS-RR-{geometry.name}-mode{int(m)}{'-locked' if lock else ''}"
    return (
        mjcf_header(name, timestep, "Euler", GRAVITY)
        + f"""
  <worldbody>
    <light pos="0.3 0.8 0.6" dir="-0.3 -0.8 -0.6" diffuse="0.8 0.8 0.8"/>
    <light pos="-0.4 0.5 0.5" dir="0.4 -0.5 -0.5" diffuse="0.4 0.4 0.4"/>
    <camera name="view" pos="{_vec(_CAMERA_POS)}" xyaxes="{_vec(_camera_axes())}"/>
    <geom type="cylinder" fromto="0 -0.12 0 0 -0.005 0" size="0.01" rgba="0.4 0.4 0.4 1"
          {invisible}/>{rr}{"".join(legs)}
  </worldbody>
  <equality>
    <connect site1="rod_end1" site2="B1" solref="{sr}" solimp="{si}"/>
    <connect site1="rod_end2" site2="B2" solref="{sr}" solimp="{si}"/>
    <joint name="seize1" joint1="slider1" polycoef="0 1 0 0 0" active="false" solref="{sr}" solimp="{si}"/>
    <joint name="seize2" joint1="slider2" polycoef="0 1 0 0 0" active="false" solref="{sr}" solimp="{si}"/>
  </equality>
  <actuator>{"".join(motors)}
  </actuator>
  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
  </sensor>
</mujoco>
"""
    )


def build_ankle(geometry: AnkleGeometry, mode: OperatingMode | int = 1, **kwargs: Any) -> MujocoModel:
    """Compile :func:`ankle_mjcf` and record the joint, site and body indices the adapters need.

    Parameters
    ----------
    geometry : AnkleGeometry
        The robot.
    mode : OperatingMode or int, optional
        1 or 2.
    **kwargs : Any
        Passed to :func:`ankle_mjcf` (``masses``, ``actuator``, ``lock_psi_y``, ``timestep``, ...).

    Returns
    -------
    MujocoModel
        ``info`` holds ``geometry``, ``mode``, the ``qpos`` and ``dof`` addresses by joint name, the
        ``sites`` B1, B2, rod_end1, rod_end2, ``platform_body``, ``locked``, the ``seize_eq`` equalities and
        ``imu_sensors``, the addresses in ``sensordata`` of the platform IMU's gyro and accelerometer.

    Raises
    ------
    InvalidParameterError
        As :func:`ankle_mjcf`, or MuJoCo is not installed.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> mm = build_ankle(load_ankle("prototype"), 1)
    >>> mm.model.nq, mm.info["locked"], sorted(mm.info["qpos"])[:3]
    (8, False, ['psi_x', 'psi_y', 'slider1'])
    """
    mujoco = load_mujoco()

    xml = ankle_mjcf(geometry, mode, **kwargs)
    mm = MujocoModel.from_xml(xml)
    model = mm.model
    names = {}
    for j in range(model.njnt):
        names[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)] = j
    info = {
        "geometry": geometry,
        "mode": check_mode(geometry, mode),
        "qpos": {n: int(model.jnt_qposadr[j]) for n, j in names.items()},
        "dof": {n: int(model.jnt_dofadr[j]) for n, j in names.items()},
        "sites": {
            n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("B1", "B2", "rod_end1", "rod_end2")
        },  # fmt: skip
        "platform_body": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform"),
        "locked": "psi_y" not in names,
        "seize_eq": [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"seize{i}") for i in (1, 2)],
        "actuator": kwargs.get("actuator") or ScrewActuator(),
        "imu_sensors": [
            int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, n)])
            for n in ("imu_gyro", "imu_accel")
        ],
    }
    mm.info.update(info)
    return mm


def set_ankle_pose(mm: MujocoModel, angles: ArrayLike, rates: ArrayLike | None = None) -> None:
    """Put the model at platform angles (rad) with the sliders and rods assembled exactly (and the rates).

    The sliders come from the inverse kinematics, the universal-joint angles
    from the rod directions; the data are reset first and ``mj_forward`` runs
    last.

    Parameters
    ----------
    mm : MujocoModel
        From :func:`build_ankle`.
    angles : array_like, shape (3,)
        Platform angles ``(psi_x, psi_y, psi_z)`` (rad); poses beyond the range of motion are accepted.
    rates : array_like, shape (3,), optional
        Their rates (rad/s); the sliders' rates follow from the velocity analysis. Default: at rest.

    Raises
    ------
    InvalidParameterError
        A pose the mode cannot take (for instance psi_y in locked mode 2) or an unreachable pose.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.ankle import load_ankle, solve_inverse_kinematics
    >>> geometry = load_ankle("prototype")
    >>> mm = build_ankle(geometry, 1)
    >>> set_ankle_pose(mm, np.radians([20.0, 10.0, 0.0]))
    >>> sliders = mm.data.qpos[[mm.info["qpos"]["slider1"], mm.info["qpos"]["slider2"]]]
    >>> bool(np.allclose(sliders, solve_inverse_kinematics(geometry, 1, np.radians([20.0, 10.0, 0.0]))))
    True
    """
    mujoco = load_mujoco()

    info = mm.info
    g, m = info["geometry"], info["mode"]
    a = check_pose(g, m, angles, allow_beyond_range=True)
    q = solve_inverse_kinematics(g, m, a, allow_beyond_range=True)
    d0, axes = rod_frames(g, m)
    data = mm.data
    mujoco.mj_resetData(mm.model, data)
    qa = info["qpos"]
    if not info["locked"]:
        data.qpos[qa["psi_y"]] = a[1]
    second = "psi_x" if m is OperatingMode.MODE_1 else "psi_z"
    data.qpos[qa[second]] = a[0] if m is OperatingMode.MODE_1 else a[2]
    pts = platform_points(g, a)
    guide = g.guide_points(q)
    for i in range(2):
        data.qpos[qa[f"slider{i + 1}"]] = q[i]
        d = (pts[i] - guide[i]) / g.rod_lengths[i]
        e1, e2 = axes[i]
        # d = sin(t2) e1 + cos(t2) (cos(t1) d0 - sin(t1) e2) for hinge t1 about e1, then t2 about e2
        t2 = math.asin(float(np.clip(d @ e1, -1.0, 1.0)))
        t1 = math.atan2(-float(d @ e2), float(d @ d0[i]))
        data.qpos[qa[f"u{i + 1}a"]] = t1
        data.qpos[qa[f"u{i + 1}b"]] = t2
    if rates is not None:
        r = np.asarray(rates, dtype=float)
        sm = slider_motion(g, m, a[None, :], r[None, :], np.zeros((1, 3)))[0]
        dq = info["dof"]
        if not info["locked"]:
            data.qvel[dq["psi_y"]] = r[1]
        data.qvel[dq[second]] = r[0] if m is OperatingMode.MODE_1 else r[2]
        for i in range(2):
            data.qvel[dq[f"slider{i + 1}"]] = sm[2 + i]
    mujoco.mj_forward(mm.model, data)


# --- the plant: MuJoCo stepped from inside the compiled loop ----------------------------------------


class MujocoAnkleIndex(NamedTuple):
    """Where the plant finds its joints, bodies, sites and equalities in MuJoCo's arrays.

    Attributes
    ----------
    slider_qpos, slider_dof : ndarray of int64, shape (2,)
        qpos and dof addresses of the sliders.
    psi_y : int
        qpos address of psi_y, -1 when it is locked.
    second : int
        qpos address of the mode's second hinge (psi_x or psi_z).
    platform_body : int
        Body id of the platform.
    sites : ndarray of int64, shape (4,)
        Site ids of B1, B2, rod_end1, rod_end2.
    seize : ndarray of int64, shape (2,)
        The (inactive) equality constraints that seize each slider.
    psi_y_dof, second_dof : int
        The dof addresses of psi_y (-1 when it is locked) and of the second hinge, where the patient's
        generalised torques are applied.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> mm = build_ankle(load_ankle("prototype"), 2)
    >>> index = mujoco_plant_component(mm, np.full(2, np.inf), True, 1.0).params.index
    >>> index.psi_y  # mode 2 as built: no psi_y hinge
    -1
    """

    slider_qpos: NDArray  # (2,) qpos addresses of the sliders
    slider_dof: NDArray  # (2,) their dof addresses
    psi_y: int  # qpos address of psi_y, -1 when it is locked
    second: int  # qpos address of the mode's second hinge (psi_x or psi_z)
    platform_body: int
    sites: NDArray  # (4,) B1, B2, rod_end1, rod_end2
    seize: NDArray  # (2,) the equality constraints that seize each slider
    psi_y_dof: int = -1  # dof address of psi_y, -1 when it is locked
    second_dof: int = -1  # dof address of the second hinge


class MujocoAnkleParams(NamedTuple):
    """The MuJoCo plant: addresses and views of the bindings' ``mjModel``/``mjData``, and the mechanism.

    Attributes
    ----------
    step : int
        Address of ``mj_step`` (:func:`~rehabkit.multibody.engine.mj_step_address`).
    model, data : int
        Addresses of the ``mjModel`` and ``mjData``.
    qpos, qvel, ctrl, xfrc_applied, site_xpos, qfrc_constraint, eq_active : ndarray
        Views of the ``mjData`` arrays of those names.
    eq_data : ndarray
        View of the ``mjModel``'s ``eq_data``.
    index : MujocoAnkleIndex
        Where the joints, bodies, sites and equalities are.
    stall_time : ndarray, shape (2,)
        When each slider seizes (s), for fault injection (inf: never).
    mp_coeffs : ndarray
        The passive ankle torque polynomial M_P(psi_x), eq. (4.79) of the ankle thesis.
    passive : float
        1 to apply M_P, 0 not to.
    kin : KinematicParams
        The mechanism's kinematic parameters for the mode.
    det_scale : float
        The unit of the singularity measure.
    substeps : int
        MuJoCo steps per control period.
    control_force : float
        The force on a slider per unit of its motor's control: ``k_m / p`` (N/A) when the control is the
        current, ``beta / p`` (N/V) when it is the voltage. The drive train's Coulomb friction is applied
        through the control too, so that the sliders' constraint forces are the rods' loads alone.
    drive : DriveParams
        The motors and bridges, as the analytic plant's (:func:`~rehabkit.mechanisms.ankle.plant.make_drive`).
    electrical : float
        1.0 when the motors have an inductance: the plant integrates each armature current over every
        MuJoCo step and the control is the current; 0.0: the control is the voltage, (6.8) with ``L_a = 0``.
    current_decay : float
        ``exp(-R_a h / L_a)`` over one MuJoCo step ``h``.
    sensordata : ndarray
        View of the ``mjData``'s ``sensordata``.
    imu_sensors : ndarray of int64, shape (2,)
        Where the IMU's gyro and accelerometer readings start in it.
    qfrc_applied : ndarray
        View of the ``mjData``'s ``qfrc_applied``: the patient's torques on the hinges.
    patient : PatientParams
        The simulated patient (:mod:`rehabkit.patient`; enabled 0.0: none), whose torque replaces M_P.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> mm = build_ankle(load_ankle("prototype"), 1)
    >>> params = mujoco_plant_component(mm, np.full(2, np.inf), True, 1.0).params
    >>> params.model == mm.model_address, params.substeps, params.passive
    (True, 4, 1.0)
    """

    step: int  # address of mj_step (engine.mj_step_address)
    model: int  # address of the mjModel
    data: int  # address of the mjData
    qpos: NDArray
    qvel: NDArray
    ctrl: NDArray
    xfrc_applied: NDArray
    site_xpos: NDArray
    qfrc_constraint: NDArray
    eq_active: NDArray
    eq_data: NDArray
    index: MujocoAnkleIndex
    stall_time: NDArray  # (2,)
    mp_coeffs: NDArray  # M_P polynomial (4.79)
    passive: float
    kin: KinematicParams
    det_scale: float
    substeps: int  # MuJoCo steps per control period
    control_force: float  # the sliders' force per unit of control (N/A, or N/V with L_a = 0)
    drive: DriveParams  # the motors and bridges (the analytic plant's)
    electrical: float  # 1.0: the control is the current the plant integrates; 0.0: the voltage (L_a = 0)
    current_decay: float  # exp(-R_a h / L_a) over one MuJoCo step h
    sensordata: NDArray
    imu_sensors: NDArray  # (2,) where the IMU's gyro and accelerometer start in sensordata
    qfrc_applied: NDArray  # the patient's torques on the hinges
    patient: PatientParams  # the simulated patient (enabled 0.0: none); with one, M_P is off


class MujocoAnkleWork(NamedTuple):
    """Scratch of the MuJoCo plant.

    Attributes
    ----------
    pts : ndarray, shape (2, 3)
        Platform points of the current pose (m).
    platform : ndarray, shape (10,)
        The platform's motion the IMU reads (:class:`~rehabkit.mechanisms.ankle.signals.Platform`): MuJoCo's
        gyro and accelerometer at the IMU's site.
    patient : ndarray, shape (4,)
        The time of the last MuJoCo step (s) and the patient's torque on ``(psi_x, psi_y, psi_z)`` over it (N m).

    Examples
    --------
    >>> import numpy as np
    >>> MujocoAnkleWork(np.zeros((2, 3)), np.zeros(10), np.zeros(4)).pts.shape
    (2, 3)
    """

    pts: NDArray  # (2, 3) platform points of the current pose
    platform: NDArray  # (10,) the platform's motion the IMU reads (signals.Platform)
    patient: NDArray  # (4,) the last step's time and the patient's torque on the three angles (N m)


def mujoco_plant_component(mm: MujocoModel, stall_time: NDArray, passive_torque: bool, det_scale: float,
                           dt: float = 1e-3, actuator: ScrewActuator | None = None,
                           bridge: HBridge = VNH2SP30, platform: NDArray | None = None,
                           patient: PatientParams | None = None) -> Component:  # fmt: skip
    """Parameters and work of the MuJoCo plant for the compiled loop (``_ankle_kernels.mujoco_ankle_plant_step``).

    Parameters
    ----------
    mm : MujocoModel
        From :func:`build_ankle`; it must stay alive while the loop runs.
    stall_time : ndarray, shape (2,)
        When each slider seizes (s; inf: never).
    passive_torque : bool
        Apply the passive ankle torque M_P(psi_x) to the platform each step.
    det_scale : float
        The unit of the singularity measure.
    dt : float, optional
        The control period (s), a whole number of MuJoCo steps.
    actuator : ScrewActuator, optional
        The motors the model was built with (``ScrewActuator()`` by default).
    bridge : HBridge, optional
        The motor drivers.
    platform : ndarray, shape (10,), optional
        The platform-motion array the plant writes for the IMU (a new one by default).
    patient : PatientParams, optional
        The simulated patient; none by default.

    Returns
    -------
    Component
        :class:`MujocoAnkleParams` and :class:`MujocoAnkleWork`.

    Raises
    ------
    InvalidParameterError
        ``dt`` is not a whole number of MuJoCo steps.

    Examples
    --------
    >>> import numpy as np
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> mm = build_ankle(load_ankle("prototype"), 1)
    >>> component = mujoco_plant_component(mm, np.full(2, np.inf), True, 1.0)
    >>> component.params.substeps, component.params.index.psi_y >= 0
    (4, True)
    """
    info, data, model = mm.info, mm.data, mm.model
    g, m = info["geometry"], info["mode"]
    qa, dof = info["qpos"], info["dof"]
    act = info.get("actuator", ScrewActuator()) if actuator is None else actuator
    h, h_l = float(model.opt.timestep), act.armature_inductance
    second = "psi_x" if m is OperatingMode.MODE_1 else "psi_z"
    s = info["sites"]
    index = MujocoAnkleIndex(
        slider_qpos=np.array([qa["slider1"], qa["slider2"]], dtype=np.int64),
        slider_dof=np.array([dof["slider1"], dof["slider2"]], dtype=np.int64),
        psi_y=int(qa.get("psi_y", -1)),
        second=int(qa[second]),
        platform_body=int(info["platform_body"]),
        sites=np.array([s["B1"], s["B2"], s["rod_end1"], s["rod_end2"]], dtype=np.int64),
        seize=np.array(info["seize_eq"], dtype=np.int64),
        psi_y_dof=int(dof.get("psi_y", -1)),
        second_dof=int(dof[second]),
    )
    patient = no_patient_params() if patient is None else patient
    params = MujocoAnkleParams(
        step=mj_step_address(), model=mm.model_address, data=mm.data_address, qpos=data.qpos, qvel=data.qvel,
        ctrl=data.ctrl, xfrc_applied=data.xfrc_applied, site_xpos=data.site_xpos,
        qfrc_constraint=data.qfrc_constraint, eq_active=data.eq_active, eq_data=model.eq_data, index=index,
        stall_time=np.asarray(stall_time, dtype=float), mp_coeffs=np.array(PASSIVE_TORQUE_COEFFICIENTS),
        passive=1.0 if (passive_torque and patient.enabled == 0.0) else 0.0, kin=g.kinematic_params(m),
        det_scale=float(det_scale),
        substeps=substeps_per_period(model, dt),
        control_force=(act.torque_constant if h_l > 0.0 else act.beta) / act.p,
        drive=make_drive(act, bridge, dt), electrical=1.0 if act.armature_inductance > 0.0 else 0.0,
        current_decay=math.exp(-act.armature_resistance * h / act.armature_inductance) if h_l > 0.0 else 0.0,
        sensordata=data.sensordata, imu_sensors=np.array(info["imu_sensors"], dtype=np.int64),
        qfrc_applied=data.qfrc_applied, patient=patient,
    )  # fmt: skip
    if platform is None:
        platform = np.zeros(PLATFORM_SIZE)
    # before the first step, what the sensors read at rest at the model's pose: no rate, gravity's specific force
    a, b = data.qpos[index.psi_y] if index.psi_y >= 0 else 0.0, data.qpos[index.second]
    pose = np.array([b, a, 0.0]) if m is OperatingMode.MODE_1 else np.array([0.0, a, b])
    rot = np.empty((3, 3))
    _imu_kernels.pose_rotation_into(pose[0], pose[1], pose[2], rot)
    platform[Platform.PSI_X : Platform.PSI_Z + 1] = pose
    platform[Platform.OMEGA_X : Platform.OMEGA_Z + 1] = 0.0
    platform[Platform.FORCE_X : Platform.FORCE_Z + 1] = -rot.T @ np.asarray(GRAVITY, dtype=float)
    platform[Platform.SENSED] = 1.0
    return Component(params, MujocoAnkleWork(np.zeros((2, 3)), platform, np.zeros(4)))


class MujocoPlant:
    """The MuJoCo multibody model of the ankle robot as a closed loop's plant (hand it to
    :func:`rehabkit.mechanisms.ankle.closed_loop.run_closed_loop`).

    The model is built from the run's geometry, mode, masses and actuator, assembled exactly at the
    reference's first pose and at rest; the loop starts from the analytic plant's signals there.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.mechanisms.ankle.closed_loop import run_closed_loop
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3, 0.2),), repetitions=1,
    ...                         rate=10.0)
    >>> result = run_closed_loop(load_ankle("prototype"), 1, prog.reference(), plant=MujocoPlant())
    >>> result.plant, result.stop_reason.label, result.metrics["max_constraint_violation_m"] < 1e-5
    ('mujoco', 'none', True)
    """

    name = "mujoco"

    def build(self, start: PlantStart) -> PlantBuild:
        """Compile the MJCF model for ``start`` and bind it to the loop kernel of the mode.

        Parameters
        ----------
        start : PlantStart
            The run's geometry, mode, masses, actuator, period, faults and first pose.

        Returns
        -------
        PlantBuild
            Keeps the MuJoCo model alive (``keepalive``).

        Examples
        --------
        >>> from rehabkit.mechanisms.ankle import load_ankle
        >>> from rehabkit.mechanisms.ankle.closed_loop import build_closed_loop
        >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
        >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3, 0.2),), repetitions=1,
        ...                         rate=10.0)
        >>> loop = build_closed_loop(load_ankle("prototype"), 1, prog.reference(), plant=MujocoPlant())  # builds
        >>> loop.meta["plant"], type(loop.keepalive[0]).__name__
        ('mujoco', 'MujocoModel')
        """
        _, x0, aux0 = analytic_start(start)  # the same start as the analytic plant
        mm = build_ankle(start.geometry, start.mode, masses=start.masses, actuator=start.actuator)
        set_ankle_pose(mm, start.first_pose)
        component = mujoco_plant_component(
            mm,
            start.stall_time,
            start.passive_torque,
            start.det_scale,
            start.dt,
            start.actuator,
            start.bridge,
            platform_motion(start),
            start.patient,
        )
        if start.mode is OperatingMode.MODE_2:
            kernel = _kernels.advance_mujoco_mode_2_locked
        else:
            kernel = _kernels.advance_mujoco_mode_1
        return PlantBuild(self.name, kernel, component, x0, aux0, keepalive=(mm,))
